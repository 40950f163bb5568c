"""The report's centering behaviour between walls (section 5, Figs. 13-17).

Distance sensors on the body see the walls (section 2.4), a controller FMU turns their
readings into the CPG's tonic drives by eq. 4-5 or, with ``control="explicit"``, into
the explicit gait's offset psi, and the swimmer of :mod:`simuun.swimmers` does the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from fmus.sensors.walls import Layout, WallError, load_layout
from orchestrator.errors import SimuunError
from orchestrator.settings import MasterSettings
from orchestrator.system import System

from .build import FmuSpec
from .calibration import explicit_gait_drift
from .roles import Roles
from .swimmers import SWIM_SETTINGS, Body, CpgSwimmer, Swimmer, add_fmu

CONTROLS = ("cpg", "explicit")
# m/s: a little below what the 7-link body swims at under each control, so that a run of
# length/speed reaches the end of a layout: smooth body, CPG about 0.3, explicit gait 0.2
# (A = 30 deg); rough body, CPG 0.054 in open water (tail first, at its drive 0.75; 0.035 to
# 0.04 through the corner layouts), explicit gait 0.12 in open water (A growing to 70 deg),
# 0.07 through the maze
NOMINAL_SPEED = {("cpg", "smooth"): 0.25, ("explicit", "smooth"): 0.15,
                 ("cpg", "rough"): 0.03, ("explicit", "rough"): 0.06}
# The explicit gait's amplitudes when none are given: growing linearly along the body to
# TAIL_AMPLITUDE at the last joint (from 2/7 of it at the first), so that the head, which
# carries the sensors, yaws little, as an eel's does (D'Aout & Aerts 1999): under a uniform
# 30 deg the head yaws by about +/-50 degrees a period, the 45 degree rays sweep from along
# a wall to across it, and the swimmer loops in the U-turn. The rough body at a uniform
# 30 deg swims at 0.055 m/s and turns 20 times more slowly per degree of psi than the
# smooth one (0.011 against 0.2 rad/s at psi = 5 deg); at 50 deg it swims at 0.15 m/s and
# turns at 0.18 rad/s at psi = 10 deg, a radius of 0.85 m
TAIL_AMPLITUDE = {"smooth": math.radians(35), "rough": math.radians(70)}
# The sensor pairs' angles (rad) when none are given, per control and body: the report's 45
# and 90 degrees; 30 and 60 for the rough body under the explicit gait, which turns more
# widely for a given psi and needs to see a wall ahead sooner (at 45 and 90 it turned back
# at the top of the U-turn). Under the CPG the rough body keeps 45 and 90: its leading tail
# meets a corner's far wall at a slant, and rays at 30 degrees, seeing that wall on the side
# it is turned to, turned it back into the corner (README, "The rough body under the CPG")
ANGLES = {("cpg", "smooth"): (math.radians(45), math.radians(90)),
          ("explicit", "smooth"): (math.radians(45), math.radians(90)),
          ("cpg", "rough"): (math.radians(45), math.radians(90)),
          ("explicit", "rough"): (math.radians(30), math.radians(60))}
# The explicit gait's gain k_psi (rad m) and derivative time tau_psi (s) when none are given.
# The rough body turns less per radian of psi (in open water at its default amplitudes, 0.51
# against the smooth body's 1.10 rad per metre swum at psi = 5 deg) and swims more slowly
# (0.07 against 0.15 m/s through the maze), so it takes the larger gain and, its loop being
# slower, the longer derivative time: at 0.3 and 1 s it took corners and the U-turn but in
# the maze it overturned at corners and turned into the dead end, at 3 s it takes all three
# with the least contact of the gains tried (README, "Through the corner layouts")
K_PSI = {"smooth": 0.1, "rough": 0.3}
# The CPG's nominal tonic drive (eq. 4's 1) when none is given; eq. 4's |k S| is bounded by
# it, so that the drives stay within [0, 2 drive]. The rough body, swimming tail first,
# turns in open water at the drives' bound 0 and 2 at 0.017 rad/s (a radius of 1.9 m), and
# at I_R - I_L = 0.2 to 1 (drives 0.9 and 1.1 to 0.5 and 1.5) the other way, at up to
# 0.030 rad/s: under the drive 1 eq. 4 steers it towards the nearer wall but at its bound.
# About the drive 0.75 it turns the right way from I_R - I_L = 0.5 to the bound 0 and 1.5
# (0.004 to 0.047 rad/s, a radius of 0.84 m there; -0.004 at 0.2), so that is its drive
# (README, "The rough body under the CPG")
DRIVE = {"smooth": 1.0, "rough": 0.75}
TAU_PSI = {"smooth": 1.0, "rough": 3.0}


def growing_amplitudes(tail: float, n_joints: int) -> tuple[float, ...]:
    """Joint amplitudes (rad, head first) growing linearly to ``tail`` at the last joint,
    from 2 / (n_joints + 1) of it at the first."""
    return tuple(tail * (i + 1) / (n_joints + 1) for i in range(1, n_joints + 1))


# the contact capsule's diameter (m): a 0.1 m link of 0.1 kg as a neutrally buoyant cylinder
LINK_WIDTH = 0.035
# The report's set-up (section 5: k = 0.029 on the latest readings; the explicit gait's law
# is ours, with the gains and the uniform 30 deg that centre it in a straight corridor),
# per control: `simuun centering --preset report`
REPORT_SETUP = {"cpg": {"k": 0.029, "window": 0.0, "drive": 1.0},
                "explicit": {"k_psi": 0.01, "tau_psi": 5.0, "amplitude": math.radians(30)}}
# Under the CPG, eq. 4's gain k (m) and the window (s) its controller averages S over, when
# none are given. The smooth body: k = 4 over one cycle of the CPG's rhythm (3.3 Hz), which
# keeps the law, near bang-bang at such a gain, from switching with the head's yaw (README:
# k from 4 to 16 takes the corners). The rough body: k = 6 over 1 s, three cycles of its
# rhythm at the drive 0.75 (2.9 Hz), a lag of 4 cm at its 0.04 m/s; averaged over one cycle,
# at k = 8 and 16, the drives swung between their bounds within cycles and the body swam
# head first, onto the layout's closed end (README, "The rough body under the CPG")
CPG_GAIN = {"smooth": 4.0, "rough": 6.0}
CPG_WINDOW = {"smooth": 0.3, "rough": 1.0}
# The contact mass m_c as a fraction of the mass the link alone offers a contact's force
# (fmus.drag_model.contact.WallContact.effective_masses: a quarter of its mass across a link
# end, all of it along the link), a lower bound of the mass the contact meets, since the
# rest of the chain only adds to it. Under the CPG a half, to spare: a push and a friction
# force at one point, and contacts on neighbouring links, share that mass (with a flat
# quarter of a link's mass, a CPG swimmer pressed into a corner spun its tail link up, step
# by step, until the body's integrator failed). Under the explicit gait twice the link's:
# the prescribed joint motion makes the body answer a force as one rigid body, whose mass
# across an end of the straight 0.7 kg body is 7 times a link's; at 1 the tail's axis ends
# crossed the walls' lines by a few mm at corners, at 3.5 (half the rigid body's mass,
# tried as such) the body's integrator failed in the U-turn
CONTACT_MASS_FRACTION = {"cpg": 0.5, "explicit": 2.0}


def layout_of(walls: str | Path) -> Layout:
    """A wall layout from a file path, inline JSON or the name of a bundled layout
    (``corridor``, ``bend``, ``maze``), a fault told in one line."""
    try:
        return load_layout(str(walls))
    except WallError as exc:
        raise SimuunError(str(exc)) from None


@dataclass(frozen=True)
class Centering(Body):
    """The closed loop of Fig. 14: body, drag, shape control, sensors and controller.

    Components: ``body``, ``drag``, ``cpg`` or ``gait``, ``sensors`` (``Sensors<N>L1x2`` for
    the report's two pairs on the head) and ``centering`` (``Centering<M>``). The body starts
    straight at the layout's start pose (centre of mass and heading), moved ``start_offset``
    metres to its left. Angles in radians.

    The explicit gait swims off at an angle to its head's start heading (see
    :func:`~simuun.calibration.explicit_gait_drift`); that ``drift`` is measured by
    :meth:`calibrated`, a step the caller runs before :meth:`system`, which only wires.
    """

    walls: str | Path = "maze"
    control: str = "cpg"
    solid: bool = True                         # walls push back (contact) or are only seen
    link_width: float = LINK_WIDTH             # m, of the links' contact capsules and clearance
    stiffness: float | None = None             # contact k (N/m), c (N s/m) and mu; None: the FMU's
    damping: float | None = None
    friction: float | None = None
    sensor_links: tuple[int, ...] = (1, 1)
    angles: tuple[float, ...] | None = None   # rad, from the direction of travel; None: ANGLES
    range: float = 1.0
    noise: float = 0.0
    seed: int = 0
    k: float | None = None                     # eq. 4's gain (m); None: CPG_GAIN
    q: tuple[float, ...] | None = None
    drive: float | None = None                 # CPG: nominal tonic drive, the bound of |k S|; None: DRIVE
    k_psi: float | None = None                 # explicit gait: psi = -k_psi (S + tau_psi dS/dt); None: K_PSI
    tau_psi: float | None = None               # None: TAU_PSI
    psi_max: float = 0.3
    psi_rate: float = 0.2                      # rad/s: psi follows its law at most this fast
    fade_in: float = 5.0                       # s: psi fades in once dS/dt is known
    window: float | None = None       # s, S averaged over it; None: CPG_WINDOW, or one wave period 1/f
    start_offset: float = 0.0
    start: tuple[float, float, float] | None = None
    stop_time: float | None = None            # None: long enough to swim the whole midline
    stop_at_exit: bool = True                 # the run ends when the head crosses the exit line
    config: str | Path | None = None          # CPG configuration (control="cpg")
    amplitude: float | tuple[float, ...] | None = None   # explicit gait: every joint's, or one per joint;
    #                                                      None: growing_amplitudes(TAIL_AMPLITUDE)
    frequency: float = 1.0
    drift: float | None = None                # rad, explicit gait: see calibrated()
    layout: Layout = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # the closed loops were tuned with the drag model beside the body (SWIM_SETTINGS)
        self.check(("range", "noise", "k", "drive", "k_psi", "tau_psi", "psi_max", "psi_rate", "fade_in", "link_width", "stiffness",
                    "damping", "friction"), embedded=False)
        if self.coupling == "embedded":
            raise SimuunError("centering keeps the drag model beside the body (coupling separate)")
        if self.k_psi is None:
            object.__setattr__(self, "k_psi", K_PSI[self.texture])
        if self.tau_psi is None:
            object.__setattr__(self, "tau_psi", TAU_PSI[self.texture])
        if self.angles is None:
            object.__setattr__(self, "angles", ANGLES[self.control, self.texture])
        if self.k is None:
            object.__setattr__(self, "k", CPG_GAIN[self.texture])
        if self.drive is None:
            object.__setattr__(self, "drive", DRIVE[self.texture])
        if self.amplitude is None:
            object.__setattr__(self, "amplitude", growing_amplitudes(TAIL_AMPLITUDE[self.texture], self.n_links - 1))
        if self.control not in CONTROLS:
            raise SimuunError(f"control must be cpg or explicit, got {self.control!r}")
        if not self.frequency > 0:
            raise SimuunError(f"frequency must be positive, got {self.frequency}")
        if len(self.angles) != len(self.sensor_links):
            raise SimuunError(f"{len(self.sensor_links)} sensor pairs need as many angles, got {len(self.angles)}")
        if self.q is not None and len(self.q) != len(self.sensor_links):
            raise SimuunError(f"{len(self.sensor_links)} sensor pairs need as many weights q, got {len(self.q)}")
        layout = layout_of(self.walls)
        object.__setattr__(self, "layout", layout)
        if self.start is None and layout.start is None:
            raise SimuunError("the wall layout gives no start pose; pass start=(x, y, heading)")
        if self.stop_time is None:
            if layout.midline is None:
                raise SimuunError("the wall layout has no midline to size the run by; pass stop_time")
            length = float(np.sum(np.hypot(*np.diff(layout.midline, axis=0).T)))
            object.__setattr__(self, "stop_time", math.ceil(length / NOMINAL_SPEED[self.control, self.texture]))
        elif not self.stop_time > 0:
            raise SimuunError(f"stop_time must be positive, got {self.stop_time}")

    @property
    def texture(self) -> str:
        """``smooth`` (lambda_N > lambda_T: the body swims against its wave) or ``rough``
        (lambda_T > lambda_N: with it, the way a polychaete does)."""
        return "smooth" if self.lambda_n > self.lambda_t else "rough"

    @property
    def leading(self) -> str:
        """The end of the body that leads, ``head`` or ``tail``. The explicit gait's wave is
        run so that either body swims head first (head to tail for the smooth body, tail to
        head for the rough one); the CPG's wave runs head to tail, so the rough body swims
        under it tail first."""
        return "tail" if self.control == "cpg" and self.texture == "rough" else "head"

    def sensor_pairs(self) -> tuple[tuple[int, ...], tuple[float, ...]]:
        """The links carrying the sensor pairs and their angles from the link axis: on the
        leading end, aimed at ``angles`` from the direction of travel (the link axis
        points to the head, so on a leading tail the angles turn by 180 degrees: the pair's
        "left" ray then still looks to the left of the direction of travel)."""
        if self.leading == "head":
            return tuple(self.sensor_links), tuple(self.angles)
        mirrored = sorted(zip((self.n_links + 1 - k for k in self.sensor_links), (a + math.pi for a in self.angles)),
                          key=lambda pair: pair[0])
        return tuple(k for k, _ in mirrored), tuple(a for _, a in mirrored)

    def swimmer(self, solid: bool | None = None) -> Swimmer | CpgSwimmer:
        """The swimmer the controller steers, in this set-up's walls when they are solid
        (``solid``: override, False for open water)."""
        solid = self.solid if solid is None else solid
        body = {**self.body(), "solid_walls": self.layout.to_json() if solid else None}
        if self.control == "cpg":
            return CpgSwimmer(config=self.config, driven=True, **body)
        # head first (see leading): the wave runs head to tail (phase lag < 0) on the smooth body
        lag = 2 * math.pi / self.n_links * (-1 if self.texture == "smooth" else 1)
        return Swimmer(amplitude=self.amplitude, frequency=self.frequency, phase_lag=lag, **body)

    def calibrated(self, fmu_dir: str | Path) -> Centering:
        """This set-up with its ``drift`` measured (explicit gait, in open water; cached), or
        that of the CPG swimmer, which starts straight and at rest and so swims off along
        its heading: 0 head first, pi tail first."""
        if self.control == "cpg":
            return replace(self, drift=0.0 if self.leading == "head" else math.pi)
        return replace(self, drift=explicit_gait_drift(self.swimmer(solid=False), fmu_dir))

    def start_pose(self) -> tuple[float, float, float]:
        """The body's start: centre of mass and the heading of its direction of travel."""
        x, y, heading = self.start if self.start is not None else self.layout.start
        return (x - self.start_offset * math.sin(heading), y + self.start_offset * math.cos(heading), heading)

    def settings(self, **changes) -> MasterSettings:
        """The master settings: the swimmers' step, up to ``stop_time`` or, with
        ``stop_at_exit`` and a layout with an exit, until the head crosses it."""
        stop_when = "sensors.exited" if self.stop_at_exit and self.layout.exit is not None else None
        return replace(SWIM_SETTINGS, stop_time=self.stop_time, stop_when=stop_when, **changes)

    def system(self, fmu_dir: str | Path) -> System:
        drift = self.drift
        if drift is None:
            if self.control == "explicit":
                raise SimuunError("the explicit gait's drift is not measured: build Centering(...).calibrated(fmu_dir)")
            drift = self.calibrated(fmu_dir).drift
        s = self.swimmer().system(fmu_dir)
        s.name = f"centering_{self.control}"
        pairs, angles = self.sensor_pairs()
        add_fmu(s, "sensors", FmuSpec("sensors", self.n_links, sensors=pairs), fmu_dir)
        add_fmu(s, "centering", FmuSpec("centering", self.n_links, sensors=pairs), fmu_dir)
        x, y, heading = self.start_pose()
        s.set("body.x0", x)
        s.set("body.y0", y)
        s.set("body.heading0", heading - drift)
        s.set("sensors.walls", self.layout.to_json())   # inline, so that a system file carries its walls
        s.set("sensors.link[*].length", self.link_length)
        s.set("sensors.link[*].width", self.link_width)
        if self.solid:   # the links' contact, and the appendages' (their own width) if any
            s.set("drag.link[*].width", self.link_width)
            for name in ("drag", "pdrag") if self.parapodia else ("drag",):
                s.set(f"{name}.contact_mass_fraction", CONTACT_MASS_FRACTION[self.control])
            if self.parapodia:
                s.set("pdrag.link[*].width", self.parapodium_width)
            for name in ("stiffness", "damping", "friction"):
                if getattr(self, name) is not None:
                    s.set(f"drag.{name}", getattr(self, name))
        for j, (angle, q) in enumerate(zip(angles, self.q or [1.0] * len(angles)), start=1):
            s.set(f"sensors.sensor[{j}].angle", angle)
            s.set(f"centering.q[{j}]", q)
        s.set("sensors.sensor[*].range", self.range)
        s.set("sensors.noise", self.noise)
        s.set("sensors.seed", self.seed)
        for name in ("k", "drive", "k_psi", "tau_psi", "psi_max", "psi_rate", "fade_in"):
            s.set(f"centering.{name}", getattr(self, name))
        s.set("centering.limit", self.drive)   # |k S| <= drive: neither drive negative
        window = self.window if self.window is not None else (1.0 / self.frequency if self.control == "explicit"
                                                              else CPG_WINDOW[self.texture])
        s.set("centering.window", window)
        for q in ("x", "y", "theta"):
            s.connect(f"body.link[*].{q}", f"sensors.link[*].{q}")
        for side in ("left", "right"):
            s.connect(f"sensors.sensor[*].{side}", f"centering.sensor[*].{side}")
        if self.control == "cpg":
            # the controller drives the CPG's sides; its left and right are those of the
            # direction of travel, which on a body swimming tail first are the body's right
            # and left: there each drive goes to the other side
            sides = ("tonic_left", "tonic_right")
            for side, cpg_side in zip(sides, sides if self.leading == "head" else sides[::-1]):
                s.connect(f"centering.{side}", f"cpg.{cpg_side}")
        else:
            s.connect("centering.offset", "gait.offset_in")
        roles = Roles.of(s)
        return replace(roles, sensors="sensors", pairs=len(pairs), controller="centering").record(s)

"""The report's swimmers: the explicit-gait swimmer (sections 3.1, 3.2.1, 4, 6) and the
neural-control swimmer (section 3.2.2).

Two couplings of the fluid (:data:`COUPLINGS`):

- ``embedded`` (the explicit-gait swimmer's default; the report embeds the force model in
  each body segment module): the body evaluates the drag of eq. 1 from its own motion
  inside its right-hand side (its ``environment`` ``fluid``, the drag model's law,
  :mod:`fmus.body_chain.environment`) and integrates it with its adaptive Dormand-Prince
  steps; the communication step is then limited only by the body's expansion of the
  gait's joint motion through its last inputs (:data:`EMBEDDED_EXPANSION_POINTS`,
  :data:`EMBEDDED_STEPS_PER_PERIOD`);
- ``separate``: three FMUs wired like the Simulink diagram of Fig. 4: the gait drives the
  body's joint motion, the body's link poses and velocities feed the drag model, and the
  drag forces act back on the links, held over a step at the mean of their linear
  extrapolation; the step is limited by that coupling's gain (:data:`COUPLING_GAIN`).

In the neural swimmer (Fig. 6) the CPG's muscle torques drive a torque-actuated body
instead, and the body's joint angles and rates go back to the muscles. A body among solid
walls keeps the separate drag (the walls' contact comes from the environment FMU), and so
does a body with parapodia unless told otherwise. A builder only wires: it builds (or reuses) the FMUs, connects
them, sets their values and records the parts' roles; it never simulates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from fmus.body_chain.parapodia import PARAPODIUM_DEFAULTS, check_parapodia_links
from fmus.cpg.gait import GAITS
from fmus.cpg.lamprey import DEFAULT_CONFIG
from orchestrator.errors import SimuunError
from orchestrator.settings import MasterSettings
from orchestrator.system import System

from .build import BuildError, FmuSpec, build_fmu
from .roles import Roles

COUPLINGS = ("embedded", "separate")
# The embedded coupling's step: the body follows over a step the polynomial through the
# joint references of its last EMBEDDED_EXPANSION_POINTS inputs (degree 11,
# fmus.body_chain.environment.joint_expansion); the default swimmer, the rough body at 30,
# 60 and 80 deg and the eels are within 0.005 % of the monolithic U at this step, where the
# quintic through two inputs is 1.2 % off and 0.026 % off at twice as many steps (README,
# "Accuracy and speed").
EMBEDDED_STEPS_PER_PERIOD = 6
EMBEDDED_EXPANSION_POINTS = 4
# the body's Dormand-Prince tolerance with the drag in it (the FMU's default is 1e-6): at
# 1e-3 the rough body is 0.12 % off
EMBEDDED_RTOL = 1e-4
# The drag is the stiff coupling: holding the forces at the mean of their linear
# extrapolation over a step makes the coupling second order (0.01 % in U at this step);
# the joint references are not predicted, the body expands them itself.
DRAG_FORCES = "body.link[*].fx body.link[*].fy body.link[*].torque"
APPENDAGE_DRAG_FORCES = "body.parapodium[*].fx body.parapodium[*].fy body.parapodium[*].torque"
SWIM_SETTINGS = MasterSettings(stop_time=15.0, step=0.01, extrapolation="linear", predict=DRAG_FORCES)
# The explicit-gait swimmer's communication step keeps the drag coupling's gain
# h f A lambda l / m (the step against the time a link's drag takes to change its motion)
# at that of the report's 7-link swimmer at 40 steps per wave period: there the error in U
# is 0.01 to 0.09 % (README, "Accuracy and speed") and it grows as the gain squared;
# twice the gain makes the rough body at 80 deg diverge.
STEPS_PER_PERIOD = 40
# The CPG swimmer's muscles, as the body takes them; predicted by the same extrapolation,
# their kinks (a motoneuron's activity is cut at zero) and the drag on a torque-driven
# body's joints (stiffer than on a prescribed shape: the body diverges at 0.02 s) leave
# U 0.18 % from the monolithic integration at 0.01 s, 0.068 % at 0.0075 s, 0.036 % at
# this step and 0.021 % at 0.005 s (6 s runs of the default CPG swimmer; README).
MUSCLES = "body.joint[*].torque body.joint[*].stiffness"
MUSCLE_COUPLINGS = ("spring-damper", "torque")
CPG_STEP = 0.00625
# The CPG swimmer carrying its fluid in the body (the embedded coupling): the body steps
# after the CPG (Gauss-Seidel) and follows over each step the quadratic through the
# muscles' active torque and stiffness at the step's start, middle and end
# (body.torque_points 2 with torque_midpoints and torque_inputs_lead, cpg.midpoint_outputs),
# in RK4 steps of at most CPG_STEP. Over 15 s of the default CPG swimmer U is then -0.0043 %
# from the monolithic integration at this step, +0.018 % at 0.02 s, +0.064 % at 0.045 s and
# +0.16 % at 0.05 s; the rough body at half of it +0.0049 % (+0.037 % at this step). Without
# the middle point, the quadratic through the last three step ends is -0.16 % off at this
# step (the motoneurons' kinks; README).
CPG_EMBEDDED_STEP = 0.025
CPG_TORQUE_POINTS = 2
# how the CPG swimmer's body integrates its steps: one classical RK4 step per step of
# settings() (the default, the centering set-ups' too), or Dormand-Prince at rtol 1e-5
CPG_BODY_INTEGRATORS = ("rk4", "dopri5")
CPG_BODY_RTOL, CPG_NEURAL_RTOL = 1e-5, 1e-3
COUPLING_GAIN = math.radians(30) * 10.0 * 0.1 / 0.1 / STEPS_PER_PERIOD


# Rotation and parking bend the half-bodies by psi (fmus.cpg.gait): without it they do not
# move. At 20 deg (7 links, A = 30 deg, f = 1 Hz) the smooth body rotates at -0.094 rad/s
# and parks at -0.094 m/s, the rough one at +0.081 rad/s and +0.081 m/s (README, "Gaits").
GAIT_BEND = math.radians(20)
# Parking moves every link along its normal at once, which stiffens the drag coupling: at
# the travelling wave's step (0.025 s) the smooth body at 30 deg fails; at half of it the
# middle link's heading stays within 3e-3 rad and the sideways speed within 1 % of a
# monolithic integration's. Steps per communication step of eq. 3's, by gait:
GAIT_STEP_DIVISOR = {"travelling": 1, "rotation": 1, "parking": 2}


# Section 6: the lateral amplitude (left to right) D'Aout & Aerts (1999) report for eels,
# as a fraction of the body length: at the tail tip forward, along the body backward
EEL_AMPLITUDE = 0.15


def wave_amplitudes(envelope: list[float], length: float, n_links: int, phase_lag: float) -> tuple[float, ...]:
    """Joint amplitudes A_i (rad, head first) that bend ``n_links`` equal links of a body
    ``length`` long into a travelling wave of lateral peak-to-peak amplitude
    ``envelope[i] * length`` at joint i, with ``phase_lag`` between joints (eq. 3).

    For a small wave y = a sin(k s - w t) the bend across one link of length l is a k^2 l,
    with k = 2 pi / wavelength and the wavelength 2 pi / |phase_lag| links.
    """
    link = length / n_links
    k = abs(phase_lag) / link
    return tuple(0.5 * e * length * k * k * link for e in envelope)


def add_fmu(system: System, name: str, spec: FmuSpec, fmu_dir: str | Path) -> None:
    """Add component ``name``: the FMU of ``spec``, built into (or reused from) ``fmu_dir``."""
    try:
        fmu = build_fmu(spec, fmu_dir)
    except BuildError as exc:
        raise SimuunError(str(exc)) from None
    system.add_component(name, fmu)


@dataclass(frozen=True)
class Body:
    """The body and the fluid every swimmer has: N equal links (section 2.1), drag eq. 1;
    ``solid_walls``: a wall layout (inline JSON) whose walls push back, the ``drag``
    component then being the environment FMU (drag and wall contact, :mod:`fmus.drag_model.contact`).

    ``parapodia``: the links whose segments carry twin appendages (section 2.1, Fig. 3-f),
    each ``parapodium_length`` long and wide and heavy as given, dragged by the fluid as
    eq. 1 with their own coefficients (along and across the appendage) from their own
    velocities. Their drag is a second instance, ``pdrag``, of the same drag FMU: the law
    is the links', only the elements and the coefficients differ, and a system swaps the
    environment of links and appendages alike (the appendages feel no walls).

    ``coupling`` (:data:`COUPLINGS`): ``embedded``, the body evaluating the drag on its
    links and appendages itself (module docstring), or ``separate``, the drag model FMUs
    ``drag`` (and ``pdrag``) beside it; None chooses embedded unless the body has parapodia
    or is among solid walls (where embedded is refused).
    """

    n_links: int = 7
    link_length: float = 0.1
    link_mass: float = 0.1
    lambda_t: float = 1.0
    lambda_n: float = 10.0
    distributed_drag: bool = False
    solid_walls: str | None = None
    parapodia: tuple[int, ...] = ()
    parapodium_length: float = PARAPODIUM_DEFAULTS["length"]
    parapodium_mass: float = PARAPODIUM_DEFAULTS["mass"]
    parapodium_width: float = PARAPODIUM_DEFAULTS["width"]
    parapodium_lambda_t: float = 0.1
    parapodium_lambda_n: float = 1.0
    coupling: str | None = None   # one of COUPLINGS; None: embedded where the body can carry its fluid

    def check(self, non_negative: tuple[str, ...] = (), embedded: bool = True) -> None:
        """Refuse a body that cannot be built, and negative values of ``non_negative`` fields;
        resolve the ``coupling`` (None: embedded if ``embedded`` and the body has neither
        parapodia nor solid walls, else separate)."""
        if self.coupling is None:   # with parapodia the start's long steps bend the path (README)
            embedded = embedded and not self.parapodia and self.solid_walls is None
            object.__setattr__(self, "coupling", COUPLINGS[0] if embedded else COUPLINGS[1])
        if self.coupling not in COUPLINGS:
            raise SimuunError(f"coupling must be one of {', '.join(COUPLINGS)}, got {self.coupling!r}")
        if self.coupling == "embedded" and self.solid_walls is not None:
            raise SimuunError("the embedded coupling carries the fluid, not the walls' contact: a body among solid "
                              "walls needs --coupling separate")
        if not isinstance(self.n_links, int) or self.n_links < 2:
            raise SimuunError(f"a swimmer needs at least 2 links, got {self.n_links}")
        for name in ("link_length", "link_mass"):
            if not getattr(self, name) > 0:
                raise SimuunError(f"{name.replace('_', ' ')} must be positive, got {getattr(self, name)}")
        for name in ("lambda_t", "lambda_n") + non_negative:
            value = getattr(self, name)
            if value is not None and not value >= 0:
                raise SimuunError(f"{name.replace('_', ' ')} must be non-negative, got {value}")
        if self.parapodia:
            try:
                object.__setattr__(self, "parapodia", check_parapodia_links(tuple(self.parapodia), self.n_links))
            except ValueError as exc:
                raise SimuunError(str(exc)) from None
            if not self.parapodium_length > 0:
                raise SimuunError(f"parapodium length must be positive, got {self.parapodium_length}")
            for name in ("parapodium_mass", "parapodium_width", "parapodium_lambda_t", "parapodium_lambda_n"):
                if not getattr(self, name) >= 0:
                    raise SimuunError(f"{name.replace('_', ' ')} must be non-negative, got {getattr(self, name)}")

    def body(self) -> dict[str, object]:
        """This body's fields, to build another set-up on the same body."""
        return {name: getattr(self, name) for name in Body.__dataclass_fields__}

    def add_body(self, s: System, actuation: str, fmu_dir: str | Path) -> None:
        """Add the body component ``body`` (``actuation``: prescribed or torque) with its
        links' and appendages' values (the swimmers' and the crawler's)."""
        if self.parapodia and actuation != "prescribed":
            raise SimuunError("parapodia move by prescribed joint motion only (the explicit gait), "
                              f"not by {actuation} actuation")
        add_fmu(s, "body", FmuSpec("body_chain", self.n_links, actuation, parapodia=self.parapodia), fmu_dir)
        s.set("body.link[*].mass", self.link_mass)
        s.set("body.link[*].length", self.link_length)
        for q in ("length", "mass", "width") if self.parapodia else ():
            s.set(f"body.parapodium[*].{q}", getattr(self, f"parapodium_{q}"))

    def add_body_and_drag(self, s: System, actuation: str, fmu_dir: str | Path) -> None:
        """Add the body (:meth:`add_body`) and the drag model with their values, and the
        appendages' drag model if the body has parapodia; with the embedded coupling, the
        body with the drag's values instead."""
        self.add_body(s, actuation, fmu_dir)
        if self.coupling == "embedded":   # the body carries the drag on its own links
            s.set("body.environment", "fluid")
            s.set("body.rtol", EMBEDDED_RTOL)
            if actuation == "prescribed":
                s.set("body.expansion_points", EMBEDDED_EXPANSION_POINTS)
            s.set("body.drag.lambda_t", self.lambda_t)
            s.set("body.drag.lambda_n", self.lambda_n)
            s.set("body.drag.distributed", self.distributed_drag)
            if self.parapodia:
                s.set("body.drag.parapodium_lambda_t", self.parapodium_lambda_t)
                s.set("body.drag.parapodium_lambda_n", self.parapodium_lambda_n)
            return
        # with solid walls the environment FMU (drag and wall contact) on the links, and on
        # the appendages, element by element
        kind = "drag_model" if self.solid_walls is None else "environment"
        add_fmu(s, "drag", FmuSpec(kind, self.n_links), fmu_dir)
        drags = [("drag", self.link_length, self.lambda_t, self.lambda_n)]
        masses = {"drag": self.link_mass}
        if self.parapodia:
            add_fmu(s, "pdrag", FmuSpec(kind, 2 * len(self.parapodia)), fmu_dir)
            masses["pdrag"] = self.parapodium_mass
            drags.append(("pdrag", self.parapodium_length, self.parapodium_lambda_t, self.parapodium_lambda_n))
        for name, length, lambda_t, lambda_n in drags:
            if self.solid_walls is not None:
                s.set(f"{name}.walls", self.solid_walls)
                s.set(f"{name}.link[*].mass", masses[name])
            s.set(f"{name}.link[*].length", length)
            s.set(f"{name}.lambda_t", lambda_t)
            s.set(f"{name}.lambda_n", lambda_n)
            s.set(f"{name}.distributed", self.distributed_drag)

    def wire_drag(self, s: System) -> None:
        """Link motion into the drag model, drag forces back onto the links (Fig. 4); the
        same for the appendages and their drag model. Embedded: nothing to wire."""
        if self.coupling == "embedded":
            return
        wire_environment(s, "drag")
        if self.parapodia:
            wire_environment(s, "pdrag", "parapodium")


def wire_environment(s: System, environment: str, elements: str = "link") -> None:
    """The motion of the body's ``elements`` (``link`` or ``parapodium``) into the
    ``environment`` component (a drag model, or another with its ports), its forces back
    onto them (Fig. 4)."""
    # the environment of drag and wall contact (solid walls) also takes the positions
    poses = ("x", "y") if "link[1].x" in s.component(environment).model.variables else ()
    for q in (*poses, "theta", "vx", "vy", "omega"):
        s.connect(f"body.{elements}[*].{q}", f"{environment}.link[*].{q}")
    for q in ("fx", "fy", "torque"):
        s.connect(f"{environment}.link[*].{q}", f"body.{elements}[*].{q}")


@dataclass(frozen=True)
class Swimmer(Body):
    """The explicit-gait swimmer; angles in radians, SI units.

    ``amplitude`` is every joint's A_i of eq. 3, or one per joint, head first. With eq. 3's
    ``+ i phi_lag``, a positive ``phase_lag`` makes the wave run from tail to head, and a
    smooth body then swims tail first (U > 0: opposite to the wave); a negative one runs
    the wave from head to tail and the body swims head first.

    ``law`` is the joint law of :mod:`fmus.cpg.gait`: eq. 3's ``travelling`` wave, or its
    variations ``rotation`` (in place) and ``parking`` (sideways); ``offset`` psi steers the
    travelling wave (default 0) and bends the half-bodies of the others (default
    :data:`GAIT_BEND`).
    """

    amplitude: float | tuple[float, ...] = math.radians(30)
    frequency: float = 1.0
    phase_lag: float | None = None  # None: 2 pi / N, one wave on the body
    offset: float | None = None     # None: 0 travelling, GAIT_BEND rotation and parking
    law: str = GAITS[0]
    stroke_amplitude: float = math.radians(30)   # A_p of the parapodial stroke
    stroke_phase: float = 0.0                    # phi_p, relative to the body wave

    def __post_init__(self) -> None:
        self.check(("frequency",))
        if self.law not in GAITS:
            raise SimuunError(f"gait must be one of {', '.join(GAITS)}, got {self.law!r}")
        if self.offset is None:
            object.__setattr__(self, "offset", 0.0 if self.law == GAITS[0] else GAIT_BEND)
        if self.phase_lag is None:
            object.__setattr__(self, "phase_lag", 2 * math.pi / self.n_links)
        if not isinstance(self.amplitude, (int, float)):   # one per joint
            amplitudes = tuple(float(a) for a in self.amplitude)
            if len(amplitudes) != self.n_links - 1 or not all(math.isfinite(a) for a in amplitudes):
                raise SimuunError(f"give one amplitude for every joint or one per joint ({self.n_links - 1}), "
                                  f"finite numbers, got {len(amplitudes)}")
            object.__setattr__(self, "amplitude", amplitudes)

    @classmethod
    def eel(cls, direction: str = "forward", **changes) -> Swimmer:
        """Section 6's eel: 20 equal links, L = 0.22 m, M = 0.013 kg, lambda_N = 0.5 and
        lambda_T = 0.01 kg/m, the explicit gait at f = 2 Hz with a wave 360/27 = 13.3 links
        (0.67 L) long; ``changes`` override any of these.

        The report set f, A_i and phi_lag from the filmed sequences of D'Aout & Aerts (1999,
        its [17]) without listing them. Ours follow the amplitude envelopes that paper's
        abstract gives, the body wave running opposite to the swimming direction in both
        (:data:`EEL_AMPLITUDE`, :func:`wave_amplitudes`):

        - ``forward`` (head first): the wave runs from head to tail (phi_lag = -27 deg),
          its lateral amplitude rising linearly from the head (which barely yaws) to 15 % of
          L at the tail tip;
        - ``backward`` (tail first): the wave runs from tail to head (phi_lag = +27 deg),
          its lateral amplitude about uniform along the body, 15 % of L.
        """
        if direction not in ("forward", "backward"):
            raise SimuunError(f"an eel swims forward or backward, not {direction!r}")
        base = dict(n_links=20, link_length=0.22 / 20, link_mass=0.013 / 20, lambda_t=0.01,
                    lambda_n=0.5, frequency=2.0, phase_lag=math.radians(27) * (-1 if direction == "forward" else 1))
        base.update({k: v for k, v in changes.items() if k != "amplitude"})
        n, lag = base["n_links"], base["phase_lag"]
        along = [i / n for i in range(1, n)]                     # the joints, head 0 to tail 1
        envelope = [EEL_AMPLITUDE * (s if direction == "forward" else 1.0) for s in along]
        base["amplitude"] = changes.get("amplitude", wave_amplitudes(envelope, n * base["link_length"], n, lag))
        return cls(**base)

    def settings(self) -> MasterSettings:
        """``simuun swim``'s master settings for this swimmer: :data:`SWIM_SETTINGS` with the
        step that gives the drag coupling the gain :data:`COUPLING_GAIN`, at most
        :data:`STEPS_PER_PERIOD` steps per wave period: 0.025 s for the default swimmer, 0.0125 s
        for the rough body at 60 deg and for the eel (2 Hz); divided by
        :data:`GAIT_STEP_DIVISOR` of the gait (0.0125 s for the default swimmer parking).
        That is the separate coupling's; the embedded one has no drag to predict and takes
        :data:`EMBEDDED_STEPS_PER_PERIOD` steps per wave period, divided the same way.

        A pair of parapodia adds the gain ``2 f A_p lambda_p l_p / m`` of its stroke's drag
        on the link's mass (lambda_p the larger of its coefficients): negligible for the
        default appendages, it sets the step of large ones (``--parapodium-lambda-n 30
        --parapodium-length 0.05`` on the rough body: 0.0083 s; 0.0125 s diverges there)."""
        if self.coupling == "embedded":
            step = 1.0 / (EMBEDDED_STEPS_PER_PERIOD * self.frequency) if self.frequency > 0 else SWIM_SETTINGS.step
            return MasterSettings(stop_time=SWIM_SETTINGS.stop_time, step=step / GAIT_STEP_DIVISOR[self.law])
        amplitude = max(map(abs, self.amplitude)) if isinstance(self.amplitude, tuple) else abs(self.amplitude)
        gain = self.frequency * amplitude * max(self.lambda_t, self.lambda_n) * self.link_length / self.link_mass
        settings = SWIM_SETTINGS
        if self.parapodia:
            settings = replace(SWIM_SETTINGS, predict=f"{DRAG_FORCES} {APPENDAGE_DRAG_FORCES}")
            gain = max(gain, 2 * self.frequency * abs(self.stroke_amplitude) * self.parapodium_length
                       * max(self.parapodium_lambda_t, self.parapodium_lambda_n) / self.link_mass)
        if not gain > 0:   # a body that does not move: no coupling to resolve
            return settings
        step = min(1.0 / (STEPS_PER_PERIOD * self.frequency), COUPLING_GAIN / gain)
        return replace(settings, step=step / GAIT_STEP_DIVISOR[self.law])

    def system(self, fmu_dir: str | Path) -> System:
        s = System("swimmer")
        self.add_gait(s, fmu_dir)
        self.add_body_and_drag(s, "prescribed", fmu_dir)
        self.wire_gait(s)
        self.wire_drag(s)
        return Roles(body="body", links=self.n_links, gait="gait", parapodia=self.parapodia).record(s)

    def add_gait(self, s: System, fmu_dir: str | Path) -> None:
        """Add the explicit gait (eq. 3 or a variation) component ``gait`` with this swimmer's
        values, and the parapodial stroke's if the body has parapodia."""
        add_fmu(s, "gait", FmuSpec("gait", self.n_links, parapodia=self.parapodia), fmu_dir)
        if self.parapodia:
            s.set("gait.stroke_amplitude", self.stroke_amplitude)
            s.set("gait.stroke_phase", self.stroke_phase)
        if isinstance(self.amplitude, tuple):
            for i, amplitude in enumerate(self.amplitude, start=1):
                s.set(f"gait.joint[{i}].amplitude", amplitude)
        else:
            s.set("gait.joint[*].amplitude", self.amplitude)
        s.set("gait.frequency", self.frequency)
        s.set("gait.phase_lag", self.phase_lag)
        s.set("gait.offset", self.offset)
        s.set("gait.law", self.law)

    def wire_gait(self, s: System) -> None:
        """The gait drives the body's joint motion (Fig. 4), and its stroke the appendages'."""
        for q in ("angle", "rate", "acceleration"):
            s.connect(f"gait.joint[*].{q}", f"body.joint[*].{q}_ref")
            if self.parapodia:
                s.connect(f"gait.parapodium[*].{q}", f"body.parapodium[*].{q}_ref")


@dataclass(frozen=True)
class CpgSwimmer(Body):
    """The neural-control swimmer of section 3.2.2 (Figs. 6, 9): the CPG FMU's muscle torques
    drive a torque-actuated body, the body's joint angles and rates feed the muscles back,
    and the body and the drag model are wired as in :class:`Swimmer`.

    ``tonic_left``/``tonic_right`` are the tonic drives (the report's I_L, I_R, nominally 1);
    ``config`` a CPG configuration JSON file (None: the bundled default); the muscle gains
    left at None keep the FMU's defaults. ``driven``: the tonic inputs are left free for a
    controller to drive (section 5) instead of being set to the constant drives.
    ``muscles``: how the muscles reach the body, ``spring-damper`` (applied by the body at
    its own joint state within a step) or ``torque`` (the CPG's torque, held over a step;
    3.6 % off the monolithic U at 0.01 s).
    ``coupling`` embedded (the default unless ``driven``): the body carries its fluid and
    takes the muscles as those of the step's end and middle, so it must step after the CPG:
    run it under :meth:`settings` (Gauss-Seidel; a shorter step is fine), not Jacobi.
    ``body_integrator`` (spring-damper muscles): ``rk4``, one classical RK4 step per step
    of :meth:`settings`, or ``dopri5`` at rtol 1e-5, 1.3 to 1.6 times the cost and no closer to the
    monolithic U at those steps (README, "The CPG swimmer's accuracy and speed").
    """

    tonic_left: float = 1.0
    tonic_right: float = 1.0
    config: str | Path | None = None
    alpha: float | None = None
    beta: float | None = None
    gamma: float | None = None
    delta: float | None = None
    driven: bool = False
    muscles: str = "spring-damper"
    body_integrator: str = "rk4"

    def __post_init__(self) -> None:
        # a controller driving the tonic inputs (centering) keeps the drag model beside the body
        self.check(("alpha", "beta", "gamma", "delta"), embedded=not self.driven and self.muscles == "spring-damper")
        if self.coupling == "embedded" and self.muscles != "spring-damper":
            raise SimuunError("the CPG swimmer carries its fluid in the body (--coupling embedded) with the "
                              "muscles as a spring-damper only")
        if self.muscles not in MUSCLE_COUPLINGS:
            raise SimuunError(f"muscles reach the body as one of {', '.join(MUSCLE_COUPLINGS)}, not {self.muscles!r}")
        if self.body_integrator not in CPG_BODY_INTEGRATORS:
            raise SimuunError(f"the CPG swimmer's body integrates with one of {', '.join(CPG_BODY_INTEGRATORS)}, "
                              f"not {self.body_integrator!r}")
        for name in ("tonic_left", "tonic_right"):
            if not math.isfinite(getattr(self, name)):
                raise SimuunError(f"{name.replace('_', ' ')} must be a finite number, got {getattr(self, name)}")
        if self.config is not None:
            path = Path(self.config)
            if not path.is_file():
                raise SimuunError(f"CPG configuration '{path}' is not a file")
            object.__setattr__(self, "config", path.resolve())

    def settings(self) -> MasterSettings:
        """``simuun swim``'s master settings under neural control. The fluid in the body:
        Gauss-Seidel (the CPG first) at :data:`CPG_EMBEDDED_STEP`, half of it for a rough body
        (lambda_T > lambda_N). The drag model beside it: :data:`SWIM_SETTINGS` with the
        muscles' active torque and stiffness predicted like the drag forces, at
        :data:`CPG_STEP`, half of it for a rough body, whose U is then 0.047 % from the
        monolithic integration over 2 s (0.41 % at the whole step). With the muscles'
        ``torque``: :data:`SWIM_SETTINGS`."""
        if self.muscles == "torque":
            return SWIM_SETTINGS
        rough = self.lambda_t > self.lambda_n
        if self.coupling == "embedded":
            return MasterSettings(stop_time=SWIM_SETTINGS.stop_time, step=CPG_EMBEDDED_STEP / (2 if rough else 1),
                                  algorithm="gauss-seidel")
        return replace(SWIM_SETTINGS, step=CPG_STEP / (2 if rough else 1), predict=f"{DRAG_FORCES} {MUSCLES}")

    def system(self, fmu_dir: str | Path) -> System:
        s = System("cpg_swimmer")
        add_fmu(s, "cpg", FmuSpec("cpg", self.n_links), fmu_dir)
        self.add_body_and_drag(s, "torque", fmu_dir)
        # the muscles reach the body as a spring-damper, which the body applies at its own
        # joint angles and rates within a step: held at the angles a step started from,
        # their stiffness and damping put U 3.6 % off the monolithic integration at 0.01 s
        if self.muscles == "torque":
            s.connect("cpg.joint[*].torque", "body.joint[*].torque")
        else:
            s.connect("cpg.joint[*].active_torque", "body.joint[*].torque")
            for q in ("stiffness", "damping"):
                s.connect(f"cpg.joint[*].{q}", f"body.joint[*].{q}")
            # the body in one classical RK4 step per communication step: its Dormand-Prince
            # at rtol 1e-5 took 16 right-hand sides per step, two thirds of the run's time,
            # and RK4 moves U by less than the coupling's own error (README, "The CPG
            # swimmer's accuracy and speed"); the neurons' kinks need the error control
            # (RK4 put the rough body's U 0.10 % off), at a loose tolerance (with the body's
            # rtol 1e-5, the FMUs' defaults moved U by 5e-5 of it and cost half as much again)
            if self.body_integrator == "rk4":
                s.set("body.integrator", "rk4")
                s.set("body.fixed_step", min(self.settings().step, CPG_STEP))
            else:
                s.set("body.rtol", CPG_BODY_RTOL)
            if self.coupling == "embedded":   # the muscles at the step's end and middle, the CPG stepping first
                s.set("body.torque_points", CPG_TORQUE_POINTS)
                s.set("body.torque_inputs_lead", True)
                s.set("body.torque_midpoints", True)
                s.set("cpg.midpoint_outputs", True)
                for q in ("active_torque", "stiffness"):
                    s.connect(f"cpg.joint[*].{q}_mid", f"body.joint[*].{q.replace('active_', '')}_mid")
            s.set("cpg.rtol", CPG_NEURAL_RTOL)
        for q in ("angle", "rate"):   # for the CPG's joint[i].torque outputs
            s.connect(f"body.joint[*].{q}", f"cpg.joint[*].{q}")
        self.wire_drag(s)
        if not self.driven:
            s.set("cpg.tonic_left", self.tonic_left)
            s.set("cpg.tonic_right", self.tonic_right)
        if self.config is not None:
            s.set("cpg.config", str(self.config))
        for name in ("alpha", "beta", "gamma", "delta"):
            if getattr(self, name) is not None:
                s.set(f"cpg.{name}", getattr(self, name))
        return Roles(body="body", links=self.n_links, cpg="cpg", segments=DEFAULT_CONFIG["segments"]).record(s)

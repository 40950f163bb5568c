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
# m/s: a little below what the report's body swims at under each control (CPG about 0.3,
# explicit gait about 0.2), so that a run of length/speed reaches the end of a layout
NOMINAL_SPEED = {"cpg": 0.25, "explicit": 0.15}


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
    sensor_links: tuple[int, ...] = (1, 1)
    angles: tuple[float, ...] = (math.radians(45), math.radians(90))
    range: float = 1.0
    noise: float = 0.0
    seed: int = 0
    k: float = 0.029
    q: tuple[float, ...] | None = None
    k_psi: float = 0.01                        # explicit gait: psi = -k_psi (S + tau_psi dS/dt)
    tau_psi: float = 5.0
    psi_max: float = 0.3
    fade_in: float = 5.0                       # s: psi fades in once dS/dt is known
    window: float | None = None       # None: one wave period 1/f for the explicit gait, 0 for the CPG
    start_offset: float = 0.0
    start: tuple[float, float, float] | None = None
    stop_time: float | None = None            # None: long enough to swim the whole midline
    config: str | Path | None = None          # CPG configuration (control="cpg")
    amplitude: float = math.radians(30)       # explicit gait (control="explicit")
    frequency: float = 1.0
    drift: float | None = None                # rad, explicit gait: see calibrated()
    layout: Layout = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.check(("range", "noise", "k", "k_psi", "tau_psi", "psi_max", "fade_in"))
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
            object.__setattr__(self, "stop_time", math.ceil(length / NOMINAL_SPEED[self.control]))
        elif not self.stop_time > 0:
            raise SimuunError(f"stop_time must be positive, got {self.stop_time}")

    def swimmer(self) -> Swimmer | CpgSwimmer:
        """The swimmer the controller steers, in open water."""
        if self.control == "cpg":
            return CpgSwimmer(config=self.config, driven=True, **self.body())
        # head first: the wave runs head to tail (phase lag < 0), as under the CPG
        return Swimmer(amplitude=self.amplitude, frequency=self.frequency,
                       phase_lag=-2 * math.pi / self.n_links, **self.body())

    def calibrated(self, fmu_dir: str | Path) -> Centering:
        """This set-up with its ``drift`` measured (explicit gait; cached) or 0 (the CPG
        swimmer starts straight and at rest, so it swims off along its heading)."""
        if self.control == "cpg":
            return replace(self, drift=0.0)
        return replace(self, drift=explicit_gait_drift(self.swimmer(), fmu_dir))

    def start_pose(self) -> tuple[float, float, float]:
        """The body's start: centre of mass and the heading of its direction of travel."""
        x, y, heading = self.start if self.start is not None else self.layout.start
        return (x - self.start_offset * math.sin(heading), y + self.start_offset * math.cos(heading), heading)

    def settings(self, **changes) -> MasterSettings:
        return replace(SWIM_SETTINGS, stop_time=self.stop_time, **changes)

    def system(self, fmu_dir: str | Path) -> System:
        drift = 0.0 if self.control == "cpg" and self.drift is None else self.drift
        if drift is None:
            raise SimuunError("the explicit gait's drift is not measured: build Centering(...).calibrated(fmu_dir)")
        s = self.swimmer().system(fmu_dir)
        s.name = f"centering_{self.control}"
        pairs = tuple(self.sensor_links)
        add_fmu(s, "sensors", FmuSpec("sensors", self.n_links, sensors=pairs), fmu_dir)
        add_fmu(s, "centering", FmuSpec("centering", self.n_links, sensors=pairs), fmu_dir)
        x, y, heading = self.start_pose()
        s.set("body.x0", x)
        s.set("body.y0", y)
        s.set("body.heading0", heading - drift)
        s.set("sensors.walls", self.layout.to_json())   # inline, so that a system file carries its walls
        s.set("sensors.link[*].length", self.link_length)
        for j, (angle, q) in enumerate(zip(self.angles, self.q or [1.0] * len(self.angles)), start=1):
            s.set(f"sensors.sensor[{j}].angle", angle)
            s.set(f"centering.q[{j}]", q)
        s.set("sensors.sensor[*].range", self.range)
        s.set("sensors.noise", self.noise)
        s.set("sensors.seed", self.seed)
        for name in ("k", "k_psi", "tau_psi", "psi_max", "fade_in"):
            s.set(f"centering.{name}", getattr(self, name))
        window = self.window if self.window is not None else (1.0 / self.frequency if self.control == "explicit" else 0.0)
        s.set("centering.window", window)
        for q in ("x", "y", "theta"):
            s.connect(f"body.link[*].{q}", f"sensors.link[*].{q}")
        for side in ("left", "right"):
            s.connect(f"sensors.sensor[*].{side}", f"centering.sensor[*].{side}")
        if self.control == "cpg":
            for side in ("tonic_left", "tonic_right"):   # the controller drives the CPG's sides
                s.connect(f"centering.{side}", f"cpg.{side}")
        else:
            s.connect("centering.offset", "gait.offset_in")
        roles = Roles.of(s)
        return replace(roles, sensors="sensors", pairs=len(pairs), controller="centering").record(s)

"""Ready-made systems: the report's explicit-gait swimmer (sections 3.1, 3.2.1, 4, 6) and
its neural-control swimmer (section 3.2.2).

Three FMUs wired like the Simulink diagram of Fig. 4: the gait drives the body's joint
motion, the body's link poses and velocities feed the drag model, and the drag forces
act back on the links. In the neural swimmer (Fig. 6) the CPG's muscle torques drive a
torque-actuated body instead, and the body's joint angles and rates go back to the muscles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .build import BuildError, FmuSpec, build_fmu, build_swimmer_fmus

from orchestrator.errors import SimuunError
from orchestrator.master import simulate
from orchestrator.settings import MasterSettings
from orchestrator.system import System

# The drag is the stiff coupling: holding the forces at the mean of their linear
# extrapolation over a step makes the coupling second order (0.01 % in U at this step);
# the joint references are not predicted, the body expands them itself.
DRAG_FORCES = "body.link[*].fx body.link[*].fy body.link[*].torque"
SWIM_SETTINGS = MasterSettings(stop_time=15.0, step=0.01, extrapolation="linear", predict=DRAG_FORCES)


@dataclass
class _Body:
    """The body and the fluid both swimmers share: equal links, drag eq. 1."""

    n_links: int = 7
    link_length: float = 0.1
    link_mass: float = 0.1
    lambda_t: float = 1.0
    lambda_n: float = 10.0
    distributed_drag: bool = False

    def _check(self, non_negative: tuple[str, ...]) -> None:
        if not isinstance(self.n_links, int) or self.n_links < 2:
            raise SimuunError(f"a swimmer needs at least 2 links, got {self.n_links}")
        for name in ("link_length", "link_mass"):
            if not getattr(self, name) > 0:
                raise SimuunError(f"{name.replace('_', ' ')} must be positive, got {getattr(self, name)}")
        for name in ("lambda_t", "lambda_n") + non_negative:
            value = getattr(self, name)
            if value is not None and not value >= 0:
                raise SimuunError(f"{name.replace('_', ' ')} must be non-negative, got {value}")

    def _fmus(self, fmu_dir: str | Path, actuation: str, extra: tuple[str, ...] = ()) -> dict[str, Path]:
        try:
            fmus = build_swimmer_fmus(self.n_links, fmu_dir, actuation=actuation)
            fmus.update({kind: build_fmu(FmuSpec(kind, self.n_links), fmu_dir) for kind in extra})
        except BuildError as exc:
            raise SimuunError(str(exc)) from None
        return fmus

    def _add_body_and_drag(self, s: System, fmus: dict[str, Path]) -> None:
        """Add the body and the drag model with their values."""
        s.add_component("body", fmus["body_chain"])
        s.add_component("drag", fmus["drag_model"])
        s.set("body.link[*].mass", self.link_mass)
        s.set("body.link[*].length", self.link_length)
        s.set("drag.link[*].length", self.link_length)
        s.set("drag.lambda_t", self.lambda_t)
        s.set("drag.lambda_n", self.lambda_n)
        s.set("drag.distributed", self.distributed_drag)

    @staticmethod
    def _wire_drag(s: System) -> None:
        """Link motion into the drag model, drag forces back onto the links (Fig. 4)."""
        for q in ("theta", "vx", "vy", "omega"):
            s.connect(f"body.link[*].{q}", f"drag.link[*].{q}")
        for q in ("fx", "fy", "torque"):
            s.connect(f"drag.link[*].{q}", f"body.link[*].{q}")


@dataclass
class Swimmer(_Body):
    """The explicit-gait swimmer; angles in radians, SI units."""

    amplitude: float = math.radians(30)
    frequency: float = 1.0
    phase_lag: float | None = None  # None: 2 pi / N, one wave on the body
    offset: float = 0.0

    def __post_init__(self) -> None:
        self._check(("frequency",))
        if self.phase_lag is None:
            self.phase_lag = 2 * math.pi / self.n_links

    @classmethod
    def eel(cls, **changes) -> "Swimmer":
        """Section 6: 20 equal links, L = 0.22 m, M = 0.013 kg, lambda_N = 0.5, lambda_T = 0.01."""
        base = dict(n_links=20, link_length=0.22 / 20, link_mass=0.013 / 20, lambda_t=0.01,
                    lambda_n=0.5, amplitude=math.radians(15), frequency=2.0, phase_lag=math.radians(27))
        base.update(changes)
        return cls(**base)

    def system(self, fmu_dir: str | Path) -> System:
        fmus = self._fmus(fmu_dir, "prescribed")
        s = System("swimmer")
        s.add_component("gait", fmus["gait"])
        self._add_body_and_drag(s, fmus)
        for q in ("angle", "rate", "acceleration"):
            s.connect(f"gait.joint[*].{q}", f"body.joint[*].{q}_ref")
        self._wire_drag(s)
        s.set("gait.joint[*].amplitude", self.amplitude)
        s.set("gait.frequency", self.frequency)
        s.set("gait.phase_lag", self.phase_lag)
        s.set("gait.offset", self.offset)
        return s


def link_lengths(system: System, body: str = "body") -> list[float]:
    """The link lengths a body component will run with."""
    comp = system.component(body)
    n = sum(1 for name in comp.model.variables if name.startswith("link[") and name.endswith("].mass"))
    return [float(system.get(f"{body}.link[{i}].length")) for i in range(1, n + 1)]


@dataclass
class CpgSwimmer(_Body):
    """The neural-control swimmer of section 3.2.2 (Figs. 6, 9): the CPG FMU's muscle torques
    drive a torque-actuated body, the body's joint angles and rates feed the muscles back,
    and the body and the drag model are wired as in :class:`Swimmer`.

    ``tonic_left``/``tonic_right`` are the tonic drives (the report's I_L, I_R, nominally 1);
    ``config`` a CPG configuration JSON file (None: the bundled default); the muscle gains
    left at None keep the FMU's defaults.
    """

    tonic_left: float = 1.0
    tonic_right: float = 1.0
    config: str | Path | None = None
    alpha: float | None = None
    beta: float | None = None
    gamma: float | None = None
    delta: float | None = None

    def __post_init__(self) -> None:
        self._check(("alpha", "beta", "gamma", "delta"))
        for name in ("tonic_left", "tonic_right"):
            if not math.isfinite(getattr(self, name)):
                raise SimuunError(f"{name.replace('_', ' ')} must be a finite number, got {getattr(self, name)}")
        if self.config is not None:
            path = Path(self.config)
            if not path.is_file():
                raise SimuunError(f"CPG configuration '{path}' is not a file")
            self.config = path.resolve()

    def system(self, fmu_dir: str | Path) -> System:
        fmus = self._fmus(fmu_dir, "torque", extra=("cpg",))
        s = System("cpg_swimmer")
        s.add_component("cpg", fmus["cpg"])
        self._add_body_and_drag(s, fmus)
        s.connect("cpg.joint[*].torque", "body.joint[*].torque")
        for q in ("angle", "rate"):
            s.connect(f"body.joint[*].{q}", f"cpg.joint[*].{q}")
        self._wire_drag(s)
        s.set("cpg.tonic_left", self.tonic_left)
        s.set("cpg.tonic_right", self.tonic_right)
        if self.config is not None:
            s.set("cpg.config", str(self.config))
        for name in ("alpha", "beta", "gamma", "delta"):
            if getattr(self, name) is not None:
                s.set(f"cpg.{name}", getattr(self, name))
        return s


def _layout_text(walls: "str | Path") -> tuple[str, object]:
    """The layout as inline JSON (so a system file carries it) and the parsed layout.

    ``walls`` is a file path, inline JSON, or the name of a bundled layout (``corridor``,
    ``bend``, ``maze``).
    """
    from fmus.sensors.walls import WallError, load_layout
    source = str(walls)
    try:
        layout = load_layout(source)
    except WallError as exc:
        raise SimuunError(str(exc)) from None
    return layout.to_json(), layout


# m/s: a little below what the report's body swims at under each control (CPG about 0.3,
# explicit gait about 0.2), so that a run of length/speed reaches the end of a layout
NOMINAL_SPEED = {"cpg": 0.25, "explicit": 0.15}


@dataclass
class Centering(_Body):
    """The report's centering behaviour (section 5, Figs. 13-17): distance sensors on the
    body see the walls, a controller FMU turns their readings into the CPG's tonic drives
    (eq. 4-5) or, with ``control="explicit"``, into the gait's offset psi.

    Components: ``body``, ``drag``, ``cpg`` or ``gait``, ``sensors`` (``Sensors<N>L1x2`` for
    the report's two pairs on the head) and ``centering`` (``Centering<M>``). The body starts
    straight at the layout's start pose (centre of mass and heading), moved ``start_offset``
    metres to its left. Angles in radians.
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

    def __post_init__(self) -> None:
        self._check(("range", "noise", "k", "k_psi", "tau_psi", "psi_max", "fade_in"))
        if self.control not in ("cpg", "explicit"):
            raise SimuunError(f"control must be cpg or explicit, got {self.control!r}")
        if len(self.angles) != len(self.sensor_links):
            raise SimuunError(f"{len(self.sensor_links)} sensor pairs need as many angles, got {len(self.angles)}")
        if self.q is not None and len(self.q) != len(self.sensor_links):
            raise SimuunError(f"{len(self.sensor_links)} sensor pairs need as many weights q, got {len(self.q)}")
        self.walls_json, self.layout = _layout_text(self.walls)
        if self.start is None and self.layout.start is None:
            raise SimuunError("the wall layout gives no start pose; pass start=(x, y, heading)")
        if self.stop_time is None:
            if self.layout.midline is None:
                raise SimuunError("the wall layout has no midline to size the run by; pass stop_time")
            length = float(np.sum(np.hypot(*np.diff(self.layout.midline, axis=0).T)))
            self.stop_time = math.ceil(length / NOMINAL_SPEED[self.control])
        elif not self.stop_time > 0:
            raise SimuunError(f"stop_time must be positive, got {self.stop_time}")

    def start_pose(self) -> tuple[float, float, float]:
        x, y, heading = self.start if self.start is not None else self.layout.start
        return (x - self.start_offset * math.sin(heading), y + self.start_offset * math.cos(heading), heading)

    def _explicit_drift(self, swimmer: "Swimmer", fmu_dir: str | Path) -> float:
        """Direction (rad) the explicit-gait swimmer travels in when started with its head
        link at heading 0.

        The gait starts at full amplitude with the body bent by eq. 3 at t = 0, and the
        head's yaw (about +/-40 degrees at A = 30 degrees) starts away from its mean, so the
        body swims off at an angle (-38 degrees for the report's body). Three cycles of the
        same swimmer in open water measure it, so that the start heading is the direction
        of travel, as for the CPG swimmer, which starts straight and at rest.
        """
        period = 1.0 / self.frequency
        run = simulate(swimmer.system(fmu_dir), replace(SWIM_SETTINGS, stop_time=3 * period),
                       output=["body.com.x", "body.com.y"])
        i, j = int(np.searchsorted(run["time"], period)), len(run) - 1
        return float(math.atan2(run["body.com.y"][j] - run["body.com.y"][i],
                                run["body.com.x"][j] - run["body.com.x"][i]))

    def settings(self, **changes) -> MasterSettings:
        return replace(SWIM_SETTINGS, stop_time=self.stop_time, **changes)

    def system(self, fmu_dir: str | Path) -> System:
        body = {f: getattr(self, f) for f in ("n_links", "link_length", "link_mass", "lambda_t", "lambda_n",
                                               "distributed_drag")}
        if self.control == "cpg":
            s = CpgSwimmer(config=self.config, **body).system(fmu_dir)
        else:
            # head first: the wave runs head to tail (phase lag < 0), as under the CPG
            swimmer = Swimmer(amplitude=self.amplitude, frequency=self.frequency,
                              phase_lag=-2 * math.pi / self.n_links, **body)
            s = swimmer.system(fmu_dir)
        s.name = f"centering_{self.control}"
        try:
            sensors = build_fmu(FmuSpec("sensors", self.n_links, sensors=tuple(self.sensor_links)), fmu_dir)
            controller = build_fmu(FmuSpec("centering", self.n_links, sensors=tuple(self.sensor_links)), fmu_dir)
        except BuildError as exc:
            raise SimuunError(str(exc)) from None
        s.add_component("sensors", sensors)
        s.add_component("centering", controller)
        x, y, heading = self.start_pose()
        if self.control == "explicit":
            heading -= self._explicit_drift(swimmer, fmu_dir)
        s.set("body.x0", x)
        s.set("body.y0", y)
        s.set("body.heading0", heading)
        s.set("sensors.walls", self.walls_json)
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
            for side in ("tonic_left", "tonic_right"):   # the controller replaces the constant drives
                s.component("cpg").values.pop(side, None)
                s.connect(f"centering.{side}", f"cpg.{side}")
        else:
            s.connect("centering.offset", "gait.offset_in")
        return s

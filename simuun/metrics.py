"""How a run went, judged as the report does (section 4, 5; SPEC conventions).

- U: mean rate of displacement of the middle link's centre (for even N the midpoint of
  the two middle centres) along the mean direction of motion, over the whole periods
  that fit in the last half of the run; positive when the body moves opposite to the
  travelling wave (eel-like), negative when it moves with it (polychaete-like).
- V = f w, with w the wavelength along the body: ``2 pi / |phase lag|`` joints of
  spacing the mean link length; efficiency ``|U / V|``.
- heading rate: mean rate of change of the middle link's heading over the same window.

Wave direction, frequency and phase lag come from the joint angles themselves, so the
analysis serves any shape control (explicit gait or CPG) alike. Which component is the
body, how many links it has and how long they are come from the system that ran
(:class:`~simuun.roles.Roles`, the system's values), never from column names.

Runs through a wall layout (section 5) are judged from the sensors FMU's outputs: whether
the head reached the exit, the least body-wall clearance, the mean offset from the midline.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from orchestrator.errors import SimuunError
from orchestrator.system import System

from .roles import Roles


@dataclass(frozen=True)
class SwimmingMetrics:
    U: float             # m/s, sign per SPEC
    V: float             # m/s, wave speed f w
    efficiency: float    # |U / V|
    heading_rate: float  # rad/s, counter-clockwise positive
    frequency: float     # Hz, of the body wave
    wavelength: float    # m
    phase_lag: float     # rad between consecutive joints; > 0: wave runs towards the head
    window: tuple[float, float]

    def as_dict(self) -> dict[str, float]:
        d = asdict(self)
        d["window"] = list(self.window)
        return d


def roles_of(system: System) -> Roles:
    """The system's recorded roles; an error telling how to record them when there are none."""
    roles = Roles.of(system)
    if roles is None:
        raise SimuunError(f"system '{system.name}' records no roles: say which component is the body, "
                          "e.g. Roles(body='body', links=7).record(system)")
    return roles


def _column(result: np.ndarray, name: str) -> NDArray:
    if name not in result.dtype.names:
        raise SimuunError(f"the results have no column '{name}' (record the body's link and joint outputs)")
    return np.asarray(result[name], dtype=float)


def middle_links(n_links: int) -> list[int]:
    """The middle link (odd N) or the two middle links (even N), 1-based."""
    return [(n_links + 1) // 2] if n_links % 2 else [n_links // 2, n_links // 2 + 1]


def dominant_frequency(t: NDArray, signals: NDArray) -> float:
    """Frequency (Hz) of the strongest oscillation common to the columns of ``signals``.

    The peak of the windowed power spectrum locates it to a frequency bin; a least-squares
    fit of one sinusoid per column then refines it within the neighbouring bins, which is
    exact for a pure sinusoid however few periods the record holds.
    """
    if len(t) < 8:
        raise SimuunError("estimating the wave frequency needs at least 8 samples")
    # the spectrum wants a uniform grid (adaptive steps give others); the fit does not
    grid = np.linspace(t[0], t[-1], len(t))
    x = np.column_stack([np.interp(grid, t, a) for a in signals.T])
    x -= x.mean(axis=0)
    power = (np.abs(np.fft.rfft(x * np.hanning(len(t))[:, None], axis=0)) ** 2).sum(axis=1)
    bin_width = 1.0 / (len(t) * (grid[1] - grid[0]))
    peak = (int(np.argmax(power[1:])) + 1) * bin_width
    tc = t - t.mean()

    def misfit(f: float) -> float:
        basis = np.column_stack((np.cos(2 * np.pi * f * tc), np.sin(2 * np.pi * f * tc), np.ones_like(tc)))
        coef, *_ = np.linalg.lstsq(basis, signals, rcond=None)
        return float(((signals - basis @ coef) ** 2).sum())

    best = minimize_scalar(misfit, bounds=(max(peak - bin_width, 0.5 * bin_width), peak + bin_width),
                           method="bounded", options={"xatol": 1e-12})
    return float(best.x)


def _phase_lag(t: NDArray, angles: NDArray, frequency: float) -> float:
    """Mean phase advance from joint i to joint i+1 at the wave frequency."""
    basis = np.exp(-2j * np.pi * frequency * t)
    c = (angles - angles.mean(axis=0)).T @ basis
    return float(np.angle(np.sum(c[1:] * np.conj(c[:-1]))))


def undulation_metrics(t: ArrayLike, centre: ArrayLike, heading: ArrayLike, joint_angles: ArrayLike,
                       link_lengths: ArrayLike, frequency: float | None = None) -> SwimmingMetrics:
    """U, V, |U/V| and heading rate from the middle of the body and the joint angles.

    ``centre`` (T, 2) and ``heading`` (T,) are the middle link's centre and heading (for
    even N the mean of the two middle links'), ``joint_angles`` (T, N-1); ``frequency``
    (Hz) is estimated from the joint angles when not given.
    """
    t, centre = np.asarray(t, dtype=float), np.asarray(centre, dtype=float)
    heading, angles = np.asarray(heading, dtype=float), np.asarray(joint_angles, dtype=float)
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    f = dominant_frequency(t[half], angles[half]) if frequency is None else float(frequency)
    if not f > 0:
        raise SimuunError("the body does not undulate: no wave frequency")
    periods = int(np.floor(0.5 * (t[-1] - t[0]) * f + 1e-9))
    if periods < 1:
        raise SimuunError(f"the run is too short: it needs at least two wave periods ({2 / f:g} s)")
    t1 = t[-1]
    t0 = t1 - periods / f
    d = np.array([np.interp(t1, t, centre[:, k]) - np.interp(t0, t, centre[:, k]) for k in (0, 1)])
    window = t >= t0 - 1e-12
    axis = np.array([np.cos(heading[window]).mean(), np.sin(heading[window]).mean()])
    lag = _phase_lag(t[window], angles[window], f)
    towards_head = 1.0 if d @ axis >= 0 else -1.0
    wave_towards_head = 1.0 if lag >= 0 else -1.0
    U = -towards_head * wave_towards_head * float(np.hypot(*d)) * f / periods
    lengths = np.asarray(link_lengths, dtype=float)
    wavelength = float(lengths.mean() * 2 * np.pi / abs(lag)) if lag else float("inf")
    V = f * wavelength
    turned = np.interp(t1, t, np.unwrap(heading)) - np.interp(t0, t, np.unwrap(heading))
    return SwimmingMetrics(U, V, abs(U / V) if np.isfinite(V) and V else 0.0, float(turned * f / periods), f,
                           wavelength, lag, (float(t0), float(t1)))


def _joint_angles(result: np.ndarray, roles: Roles) -> NDArray:
    return np.column_stack([_column(result, f"{roles.body}.joint[{i}].angle") for i in range(1, roles.links)])


def link_positions(result: np.ndarray, roles: Roles) -> tuple[NDArray, NDArray]:
    """Every link centre's x and y, one column per link (head first)."""
    links = range(1, roles.links + 1)
    return (np.column_stack([_column(result, f"{roles.body}.link[{i}].x") for i in links]),
            np.column_stack([_column(result, f"{roles.body}.link[{i}].y") for i in links]))


def swimming_metrics(result: np.ndarray, system: System, frequency: float | None = None) -> SwimmingMetrics:
    """U, V, |U/V| and heading rate of the body of ``system`` in its ``result``."""
    roles = roles_of(system)

    def middle(q: str) -> NDArray:
        return np.mean([_column(result, f"{roles.body}.link[{i}].{q}") for i in middle_links(roles.links)], axis=0)

    return undulation_metrics(_column(result, "time"), np.column_stack((middle("x"), middle("y"))),
                              middle("theta"), _joint_angles(result, roles), roles.link_lengths(system), frequency)


def cpg_metrics(result: np.ndarray, system: System, window: tuple[float, float]) -> dict[str, float | list[float]]:
    """What the CPG of ``system`` produced over ``window`` (e.g. :attr:`SwimmingMetrics.window`):
    the frequency of its motoneuron rhythm (Hz, from left minus right activity of every
    segment) and each joint's amplitude (degrees, half the range of its angle)."""
    roles = roles_of(system)
    if roles.cpg is None:
        raise SimuunError(f"system '{system.name}' has no CPG")
    t = _column(result, "time")
    w = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    rhythm = np.column_stack([_column(result, f"{roles.cpg}.segment[{k}].left")
                              - _column(result, f"{roles.cpg}.segment[{k}].right")
                              for k in range(1, roles.segments + 1)])
    angles = _joint_angles(result, roles)[w]
    return {"cpg_frequency": dominant_frequency(t[w], rhythm[w]),
            "joint_amplitudes": [float(np.degrees(a)) for a in 0.5 * np.ptp(angles, axis=0)]}


@dataclass(frozen=True)
class CenteringMetrics:
    """How a run through a wall layout went (report section 5), from the outputs of a
    sensors FMU: up to the step the head crossed the exit line, or over the whole run
    when it never did."""

    reached_exit: bool
    exit_time: float | None    # s, when the head crossed the exit line
    min_clearance: float       # m, least distance between body and wall; <= 0: contact
    mean_offset: float         # m, mean |distance of the head from the passage's midline|
    touched: bool              # the body touched a wall

    def as_dict(self) -> dict:
        return asdict(self)


def centering_metrics(result: np.ndarray, system: System) -> CenteringMetrics:
    """Exit, clearance and midline offset from the sensors component's ``exited``,
    ``clearance``, ``min_clearance`` and ``head_offset``."""
    roles = roles_of(system)
    if roles.sensors is None:
        raise SimuunError(f"system '{system.name}' has no distance sensors")
    sensors = roles.sensors
    t = _column(result, "time")
    exited = _column(result, f"{sensors}.exited") > 0.5
    clearance = _column(result, f"{sensors}.clearance")
    offset = _column(result, f"{sensors}.head_offset")
    end = int(np.argmax(exited)) + 1 if exited.any() else len(t)
    # the FMU's running minimum also covers the steps between recorded rows
    low = float(min(clearance[:end].min(), _column(result, f"{sensors}.min_clearance")[end - 1]))
    return CenteringMetrics(bool(exited.any()), float(t[end - 1]) if exited.any() else None, low,
                            float(np.mean(np.abs(offset[:end]))), low <= 0.0)


def columns_read(roles: Roles) -> list[str]:
    """The outputs (``[*]`` patterns) that :func:`summary` and the figures of
    :mod:`simuun.figures` read from a run of a system with these roles."""
    body = [f"{roles.body}.link[*].{q}" for q in ("x", "y", "theta")] + [f"{roles.body}.joint[*].angle"]
    cpg = [] if roles.cpg is None else [f"{roles.cpg}.segment[*].{side}" for side in ("left", "right")]
    sensors = [] if roles.sensors is None else (
        [f"{roles.sensors}.sensor[*].{side}" for side in ("left", "right")]
        + [f"{roles.sensors}.{name}" for name in ("exited", "clearance", "min_clearance", "head_offset")])
    controller = [] if roles.controller is None else [f"{roles.controller}.{name}"
                                                      for name in ("tonic_left", "tonic_right", "offset")]
    return body + cpg + sensors + controller


def summary(result: np.ndarray, system: System) -> dict[str, object]:
    """The figures of a run, as ``simuun ... --json`` prints them, chosen by the system's roles:
    U, V, efficiency, heading rate, frequency and wavelength of the body; the CPG's rhythm
    and joint amplitudes when a CPG drives it; exit, clearance and midline offset when
    sensors see walls."""
    roles = roles_of(system)
    m = swimming_metrics(result, system)
    figures: dict[str, object] = {"U": m.U, "V": m.V, "efficiency": m.efficiency, "heading_rate": m.heading_rate,
                                  "frequency": m.frequency, "wavelength": m.wavelength}
    if roles.cpg is not None:
        figures.update(cpg_metrics(result, system, m.window))
    if roles.sensors is not None:
        figures.update(centering_metrics(result, system).as_dict())
    return figures

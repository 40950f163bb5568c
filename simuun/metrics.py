"""Swimming performance from recorded results (report section 4, SPEC conventions).

- U: mean rate of displacement of the middle link's centre (for even N the midpoint of
  the two middle centres) along the mean direction of motion, over the whole periods
  that fit in the last half of the run; positive when the body moves opposite to the
  travelling wave (eel-like), negative when it moves with it (polychaete-like).
- V = f w, with w the wavelength along the body: ``2 pi / |phase lag|`` joints of
  spacing the mean link length; efficiency ``|U / V|``.
- heading rate: mean rate of change of the middle link's heading over the same window.

Wave direction, frequency and phase lag come from the joint angles themselves, so the
analysis serves any shape control (explicit gait or CPG) alike.

Runs through a wall layout (section 5) are judged from a sensors FMU's outputs: whether the
head reached the exit, the least body-wall clearance, the mean offset from the midline.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from orchestrator.errors import SimuunError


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


def _column(result: np.ndarray, name: str) -> np.ndarray:
    if name not in result.dtype.names:
        raise SimuunError(f"the results have no column '{name}' (record the body's link and joint outputs)")
    return np.asarray(result[name], dtype=float)


def indices_of(result: np.ndarray, pattern: str) -> list[int]:
    """The indices j = 1, 2, ... for which ``pattern.format(j)`` is a column, up to the first gap."""
    j = 1
    while pattern.format(j) in result.dtype.names:
        j += 1
    return list(range(1, j))


def n_links_of(result: np.ndarray, body: str = "body") -> int:
    n = len(indices_of(result, f"{body}.link[{{}}].x"))
    if n < 2:
        raise SimuunError(f"the results hold no link positions of a body component '{body}'")
    return n


def dominant_frequency(t: np.ndarray, angles: np.ndarray) -> float:
    """Frequency (Hz) of the strongest oscillation common to the joints.

    The peak of the windowed power spectrum locates it to a frequency bin; a least-squares
    fit of one sinusoid per joint then refines it within the neighbouring bins, which is
    exact for a pure sinusoid however few periods the record holds.
    """
    if len(t) < 8:
        raise SimuunError("estimating the wave frequency needs at least 8 samples")
    # the spectrum wants a uniform grid (adaptive steps give others); the fit does not
    grid = np.linspace(t[0], t[-1], len(t))
    x = np.column_stack([np.interp(grid, t, a) for a in angles.T])
    x -= x.mean(axis=0)
    power = (np.abs(np.fft.rfft(x * np.hanning(len(t))[:, None], axis=0)) ** 2).sum(axis=1)
    bin_width = 1.0 / (len(t) * (grid[1] - grid[0]))
    peak = (int(np.argmax(power[1:])) + 1) * bin_width
    tc = t - t.mean()

    def misfit(f: float) -> float:
        basis = np.column_stack((np.cos(2 * np.pi * f * tc), np.sin(2 * np.pi * f * tc), np.ones_like(tc)))
        coef, *_ = np.linalg.lstsq(basis, angles, rcond=None)
        return float(((angles - basis @ coef) ** 2).sum())

    best = minimize_scalar(misfit, bounds=(max(peak - bin_width, 0.5 * bin_width), peak + bin_width),
                           method="bounded", options={"xatol": 1e-12})
    return float(best.x)


def _phase_lag(t: np.ndarray, angles: np.ndarray, frequency: float) -> float:
    """Mean phase advance from joint i to joint i+1 at the wave frequency."""
    basis = np.exp(-2j * np.pi * frequency * t)
    c = (angles - angles.mean(axis=0)).T @ basis
    return float(np.angle(np.sum(c[1:] * np.conj(c[:-1]))))


def swimming_metrics(result: np.ndarray, link_lengths: np.ndarray | list[float], body: str = "body",
                     frequency: float | None = None) -> SwimmingMetrics:
    """U, V, |U/V| and heading rate of the body component ``body`` in ``result``."""
    n = n_links_of(result, body)
    t = _column(result, "time")
    angles = np.column_stack([_column(result, f"{body}.joint[{i}].angle") for i in range(1, n)])
    half = t >= t[0] + 0.5 * (t[-1] - t[0])
    f = dominant_frequency(t[half], angles[half]) if frequency is None else float(frequency)
    if not f > 0:
        raise SimuunError("the body does not undulate: no wave frequency")
    periods = int(np.floor(0.5 * (t[-1] - t[0]) * f + 1e-9))
    if periods < 1:
        raise SimuunError(f"the run is too short: it needs at least two wave periods ({2 / f:g} s)")
    t1 = t[-1]
    t0 = t1 - periods / f
    mid = [(n + 1) // 2] if n % 2 else [n // 2, n // 2 + 1]

    def middle(q: str) -> np.ndarray:
        return np.mean([_column(result, f"{body}.link[{i}].{q}") for i in mid], axis=0)

    x, y, heading = middle("x"), middle("y"), middle("theta")
    d = np.array([np.interp(t1, t, x) - np.interp(t0, t, x), np.interp(t1, t, y) - np.interp(t0, t, y)])
    window = (t >= t0 - 1e-12)
    axis = np.array([np.cos(heading[window]).mean(), np.sin(heading[window]).mean()])
    lag = _phase_lag(t[window], angles[window], f)
    towards_head = 1.0 if d @ axis >= 0 else -1.0
    wave_towards_head = 1.0 if lag >= 0 else -1.0
    U = -towards_head * wave_towards_head * float(np.hypot(*d)) * f / periods
    lengths = np.asarray(link_lengths, dtype=float)
    wavelength = float(lengths.mean() * 2 * np.pi / abs(lag)) if lag else float("inf")
    V = f * wavelength
    heading_rate = float((np.interp(t1, t, np.unwrap(heading)) - np.interp(t0, t, np.unwrap(heading)))
                         * f / periods)
    return SwimmingMetrics(U, V, abs(U / V) if np.isfinite(V) and V else 0.0, heading_rate, f,
                           wavelength, lag, (float(t0), float(t1)))


def cpg_metrics(result: np.ndarray, window: tuple[float, float], cpg: str = "cpg",
                body: str = "body") -> dict[str, float | list[float]]:
    """What a CPG produced over ``window`` (e.g. :attr:`SwimmingMetrics.window`): the
    frequency of its motoneuron rhythm (Hz, from left minus right activity of every
    segment) and each joint's amplitude (degrees, half the range of its angle)."""
    t = np.asarray(result["time"])
    w = (t >= window[0] - 1e-12) & (t <= window[1] + 1e-12)
    segments = [name[len(f"{cpg}.segment["):].split("]")[0] for name in result.dtype.names
                if name.startswith(f"{cpg}.segment[") and name.endswith("].left")]
    if not segments:
        raise SimuunError(f"the results hold no motoneuron outputs of a CPG component '{cpg}'")
    rhythm = np.column_stack([_column(result, f"{cpg}.segment[{k}].left") - _column(result, f"{cpg}.segment[{k}].right")
                              for k in segments])
    n = n_links_of(result, body)
    angles = np.column_stack([_column(result, f"{body}.joint[{i}].angle") for i in range(1, n)])[w]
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


def centering_metrics(result: np.ndarray, sensors: str = "sensors") -> CenteringMetrics:
    """Exit, clearance and midline offset from ``<sensors>.exited``, ``.clearance``,
    ``.min_clearance`` and ``.head_offset``."""
    t = _column(result, "time")
    exited = _column(result, f"{sensors}.exited") > 0.5
    clearance = _column(result, f"{sensors}.clearance")
    offset = _column(result, f"{sensors}.head_offset")
    end = int(np.argmax(exited)) + 1 if exited.any() else len(t)
    # the FMU's running minimum also covers the steps between recorded rows
    low = float(min(clearance[:end].min(), _column(result, f"{sensors}.min_clearance")[end - 1]))
    return CenteringMetrics(bool(exited.any()), float(t[end - 1]) if exited.any() else None, low,
                            float(np.mean(np.abs(offset[:end]))), low <= 0.0)


"""Report Fig. 9 beside Fig. 5: joint angles and body shape under neural control and under
the explicit gait, both co-simulated through the FMUs (smooth 7-link body).

Under neural control the joints are driven by muscle torques, so the angles are whatever
the muscles, the links and the water make of the motoneuron bursts: not quite sinusoids,
with amplitudes that differ from joint to joint (report 3.2.2). The explicit gait
prescribes A = 30 deg, f = 1 Hz, phi_lag = 2 pi / 7 (eq. 3). Writes ``results/cpg_fig9.png``.

    ./venv-run python examples/cpg_fig9.py
"""

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from orchestrator import simulate  # noqa: E402
from simuun.metrics import swimming_metrics  # noqa: E402
from simuun.swimmers import CpgSwimmer, Swimmer  # noqa: E402

OUT = Path("results")
N, LENGTH = 7, 0.1


def run(swimmer, stop: float):
    system = swimmer.system(OUT / "fmus")
    # each swimmer's own coupling (the CPG swimmer's body steps after the CPG), rows every 0.01 s
    result = simulate(system, replace(swimmer.settings(), stop_time=stop, step=0.01))
    return result, swimming_metrics(result, system)


def body_outline(result: np.ndarray, k: int, origin: np.ndarray, heading: float) -> np.ndarray:
    """Joint and end points of the body at row k, in a frame moving with the mean motion."""
    theta = np.array([result[f"body.link[{i}].theta"][k] for i in range(1, N + 1)])
    centre = np.array([[result[f"body.link[{i}].x"][k], result[f"body.link[{i}].y"][k]] for i in range(1, N + 1)])
    axis = np.column_stack((np.cos(theta), np.sin(theta)))
    points = np.vstack((centre[0] + 0.5 * LENGTH * axis[0], centre - 0.5 * LENGTH * axis))
    c, s = np.cos(-heading), np.sin(-heading)
    return (points - origin) @ np.array([[c, s], [-s, c]])


def panel(axes, result, metrics, title: str) -> None:
    t = result["time"]
    period = 1 / metrics.frequency
    shown = t >= t[-1] - 2 * period
    for i in range(1, N):
        axes[0].plot(t[shown] - t[shown][0], np.degrees(result[f"body.joint[{i}].angle"][shown]),
                     label=f"phi_{i}", lw=1.1)
    axes[0].set_xlabel("time (s), last two cycles")
    axes[0].set_ylabel("joint angle (deg)")
    axes[0].set_title(f"{title}: f = {metrics.frequency:.2f} Hz, U = {metrics.U:+.3f} m/s", fontsize=10)
    axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    axes[0].grid(alpha=0.3)
    last = np.nonzero(t >= t[-1] - period)[0]
    mid = (N + 1) // 2
    heading = float(np.angle(np.mean([np.exp(1j * result[f"body.link[{i}].theta"][last])
                                       for i in range(1, N + 1)])))
    origin = np.array([result[f"body.link[{mid}].x"][last].mean(), result[f"body.link[{mid}].y"][last].mean()])
    colours = plt.cm.viridis(np.linspace(0, 1, 8, endpoint=False))
    for colour, k in zip(colours, last[:: max(1, len(last) // 8)]):
        p = body_outline(result, k, origin, heading)
        axes[1].plot(p[:, 0], p[:, 1], "-o", ms=2, lw=1.2, color=colour)
        axes[1].plot(p[0, 0], p[0, 1], "o", color="crimson", ms=4)
    axes[1].set_aspect("equal")
    axes[1].set_xlabel("along the mean heading (m); head in red")
    axes[1].set_ylabel("lateral (m)")
    axes[1].set_title("body shape over one cycle", fontsize=10)
    axes[1].grid(alpha=0.3)


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    neural, neural_m = run(CpgSwimmer(), 6.0)
    explicit, explicit_m = run(Swimmer(), 6.0)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), dpi=110, gridspec_kw={"height_ratios": (2, 1.3)})
    panel(axes[:, 0], neural, neural_m, "neural control (CPG)")
    panel(axes[:, 1], explicit, explicit_m, "explicit gait (eq. 3)")
    fig.suptitle("Joint angles and body shape: neural control (cf. report Fig. 9) and explicit gait (Fig. 5)")
    fig.tight_layout()
    path = OUT / "cpg_fig9.png"
    fig.savefig(path)
    print("wrote", path)

"""Report Fig. 9 beside Fig. 5: joint angles and body shape under neural control and under
the explicit gait, both co-simulated through the FMUs (smooth 7-link body).

Under neural control (:class:`simuun.CpgSwimmer`) the joints are driven by muscle torques,
so the angles are whatever the muscles, the links and the water make of the motoneuron
bursts: not quite sinusoids, with amplitudes that differ from joint to joint (report
3.2.2). The explicit gait (:class:`simuun.Swimmer`) prescribes A = 30 deg, f = 1 Hz,
phi_lag = 2 pi / 7 (eq. 3). Writes ``results/cpg_fig9.png``.

    ./venv-run python examples/cpg_fig9.py
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import simuun
from simuun.metrics import body_points

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 6))  # s; the tests shorten it


def panel(axes, run: simuun.Run, title: str) -> None:
    """The joint angles over the last two cycles, and the body over the last one in a
    frame moving with its mean motion."""
    t, m = run.result["time"], run.metrics
    shown = t >= t[-1] - 2 / m.frequency
    for i, name in enumerate(run.columns("body.joint[*].angle"), start=1):
        axes[0].plot(t[shown] - t[shown][0], np.degrees(run.result[name][shown]), lw=1.1, label=f"phi_{i}")
    axes[0].set(xlabel="time (s), last two cycles", ylabel="joint angle (deg)")
    axes[0].set_title(f"{title}: f = {m.frequency:.2f} Hz, U = {m.U:+.3f} m/s", fontsize=10)
    axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    last = np.nonzero(t >= t[-1] - 1 / m.frequency)[0]
    points = body_points(run.result, run.system)[last]  # (rows, N + 1, 2), head tip first
    theta = np.column_stack([run.result[name][last] for name in run.columns("body.link[*].theta")])
    heading = np.angle(np.exp(1j * theta).mean())  # the links' mean heading
    rotation = np.array([[np.cos(heading), -np.sin(heading)], [np.sin(heading), np.cos(heading)]])
    frame = (points - points.mean(axis=(0, 1))) @ rotation  # along and across the mean heading
    shapes = range(0, len(last), max(1, len(last) // 8))  # eight over the cycle
    for colour, k in zip(plt.cm.viridis(np.linspace(0, 1, 8, endpoint=False)), shapes):
        axes[1].plot(frame[k, :, 0], frame[k, :, 1], "-o", ms=2, lw=1.2, color=colour)
        axes[1].plot(frame[k, 0, 0], frame[k, 0, 1], "o", color="crimson", ms=4)
    axes[1].set_aspect("equal")
    axes[1].set(xlabel="along the mean heading (m); head in red", ylabel="lateral (m)")
    axes[1].set_title("body shape over one cycle", fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)


if __name__ == "__main__":
    # each swimmer under its own master settings (the CPG swimmer's body steps after the
    # CPG) but for the step, 0.01 s: a row every 0.01 s
    neural = simuun.CpgSwimmer().run(stop_time, step=0.01)
    explicit = simuun.Swimmer().run(stop_time, step=0.01)
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), dpi=110, gridspec_kw={"height_ratios": (2, 1.3)})
    panel(axes[:, 0], neural, "neural control (CPG)")
    panel(axes[:, 1], explicit, "explicit gait (eq. 3)")
    fig.suptitle("Joint angles and body shape: neural control (cf. report Fig. 9) and explicit gait (Fig. 5)")
    fig.tight_layout()
    Path("results").mkdir(exist_ok=True)
    fig.savefig("results/cpg_fig9.png")
    print(
        f"neural control: U = {neural.metrics.U:+.4f} m/s at {neural.metrics.frequency:.3f} Hz; "
        f"explicit gait: U = {explicit.metrics.U:+.4f} m/s"
    )
    print("wrote results/cpg_fig9.png")

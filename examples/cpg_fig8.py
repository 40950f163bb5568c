"""Report Fig. 8: tonic inputs and the motoneuron outputs they shape, with the CPG FMU alone.

The CPG FMU is run by fmpy, as any FMI tool would run it, with its tonic inputs as
piecewise-constant signals: equal drives, then a step up of the left one, then of the
right one. Two pictures:

* ``results/cpg_fig8.png``: the tonic inputs and the left/right motoneuron outputs of the
  six segments that drive the joints (3, 6, ..., 18): the stronger side's bursts grow
  within a cycle, which is what steers the body;
* ``results/cpg_drive.png``: the CPG's frequency and burst amplitude against the tonic
  drive (equal on both sides), measured on the same FMU.

The FMU is built once into this machine's cache (``simuun.build.default_fmu_dir()``).

    ./venv-run python examples/cpg_fig8.py
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from fmpy import simulate_fmu

from simuun.build import FmuSpec, build_fmu, default_fmu_dir

stop_time = float(os.environ.get("SIMUUN_EXAMPLE_STOP_TIME", 6))  # s of each run; the tests shorten it
OUT = Path("results")
STEP = 0.01
JOINT_SEGMENTS = (3, 6, 9, 12, 15, 18)  # the default configuration's, for the 7-link body


def run(fmu: Path, changes: list[tuple[float, float, float]], stop: float) -> np.ndarray:
    """Simulate with tonic inputs (I_L, I_R) switching at the given times."""
    rows = []
    for k, (t, left, right) in enumerate(changes):
        if k:
            rows.append((t, *changes[k - 1][1:]))  # hold until the switch: a step
        rows.append((t, left, right))
    rows.append((stop, *changes[-1][1:]))
    joints = [f"joint[{i}].{q}" for i in range(1, 7) for q in ("angle", "rate")]  # no body: held at 0
    signals = np.array(
        [row + (0.0,) * len(joints) for row in rows],
        dtype=[("time", float), ("tonic_left", float), ("tonic_right", float)] + [(name, float) for name in joints],
    )
    outputs = [f"segment[{k}].{side}" for k in range(1, 21) for side in ("left", "right")]
    return simulate_fmu(
        str(fmu), start_time=0.0, stop_time=stop, step_size=STEP, input=signals, output=outputs, output_interval=STEP
    )


def rhythm(result: np.ndarray, segment: int, since: float) -> tuple[float, float]:
    """Frequency (upward zero crossings of M_L - M_R) and peak-to-peak of M_L after ``since``."""
    t = result["time"]
    w = t >= since
    x = result[f"segment[{segment}].left"][w] - result[f"segment[{segment}].right"][w]
    x = x - x.mean()
    k = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    crossings = t[w][k] - x[k] * STEP / (x[k + 1] - x[k])
    return (len(crossings) - 1) / (crossings[-1] - crossings[0]), float(np.ptp(result[f"segment[{segment}].left"][w]))


def figure8(fmu: Path) -> Path:
    stop = stop_time
    changes = [(0.0, 1.0, 1.0), (stop / 3, 1.3, 1.0), (2 * stop / 3, 1.0, 1.3)]
    r = run(fmu, changes, stop)
    t = r["time"]
    fig, axes = plt.subplots(len(JOINT_SEGMENTS) + 1, 1, figsize=(9, 10), sharex=True, dpi=110)
    edges = [c[0] for c in changes] + [stop]
    axes[0].step(edges, [c[1] for c in changes] + [changes[-1][1]], where="post", color="tab:blue", label="I_L")
    axes[0].step(edges, [c[2] for c in changes] + [changes[-1][2]], where="post", color="tab:red", ls="--", label="I_R")
    axes[0].set_ylabel("tonic input")
    axes[0].legend(loc="upper left", fontsize=8, ncol=2)
    for ax, (j, seg) in zip(axes[1:], enumerate(JOINT_SEGMENTS, 1)):
        ax.plot(t, r[f"segment[{seg}].left"], color="tab:blue", lw=0.9, label="left M")
        ax.plot(t, r[f"segment[{seg}].right"], color="tab:red", lw=0.9, label="right M")
        ax.set_ylabel(f"joint {j}\n(seg. {seg})", fontsize=8)
        ax.set_ylim(-0.05, 1.0)
    axes[1].legend(loc="upper left", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Tonic inputs and the motoneuron outputs of the joint-driving oscillators (cf. report Fig. 8)")
    fig.tight_layout()
    path = OUT / "cpg_fig8.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def drive_curves(fmu: Path) -> Path:
    drives = np.array([0.4, 0.6, 0.8, 1.0, 1.3, 1.6, 2.0, 2.5, 3.0])
    measured = np.array([rhythm(run(fmu, [(0.0, d, d)], stop_time), 10, since=stop_time / 2) for d in drives])
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=110)
    a.plot(drives, measured[:, 0], "o-")
    a.set_xlabel("tonic drive I_L = I_R")
    a.set_ylabel("CPG frequency (Hz)")
    b.plot(drives, measured[:, 1], "o-", color="tab:green")
    b.set_xlabel("tonic drive I_L = I_R")
    b.set_ylabel("motoneuron burst amplitude")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.suptitle("Frequency and amplitude of the CPG against its tonic drive (segment 10)")
    fig.tight_layout()
    path = OUT / "cpg_drive.png"
    fig.savefig(path)
    plt.close(fig)
    for d, (f, amp) in zip(drives, measured):
        print(f"tonic {d:4.2f}: {f:5.3f} Hz, amplitude {amp:.3f}")
    return path


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    cpg = build_fmu(FmuSpec("cpg", 7), default_fmu_dir())
    print("wrote", figure8(cpg))
    print("wrote", drive_curves(cpg))

"""Real-time factors of the default swimmer through our FMUs and of MuJoCo's swimmer, same run.

What a user might pick instead of simuun is a physics engine with a fluid model. MuJoCo's
swimmer here: 7 capsules 0.1 m long (radius 0.01 m), 0.1 kg each, in a plane (free x, y and
heading, hinges between links), position servos following eq. 3 (A = 30 deg, f = 1 Hz,
phi_lag = 2 pi / 7), MuJoCo's built-in fluid model with density 1000 and viscosity 0.001
(water), RK4 at 1 ms, and a Python loop setting the servo targets at every step, as a user
scripting a gait would. Its drag is MuJoCo's own, so its speed differs from ours: only the
pace is compared. Ours: ``simuun swim``'s defaults (``Swimmer().settings()``: the body
carrying its drag, 12 steps per wave period), whose U is checked against the monolithic
tight-tolerance integration in the same run.

Each time is the best of ``--repeat`` and covers everything a run needs after the
model exists: for MuJoCo compiling the model and stepping it, for us ``simulate`` (unpacking
and loading the FMUs, initialising, stepping, freeing). Wall and CPU time are both printed:
on a machine shared with other programs, CPU time is the steadier measure of the work.

    ./venv-run pip install -e '.[bench]'       # mujoco, for this benchmark only
    ./venv-run python benchmarks/versus_mujoco.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from orchestrator import simulate
from simuun.metrics import swimming_metrics
from simuun.monolithic import reference_metrics
from simuun.swimmers import Swimmer

LINKS, LENGTH, MASS, RADIUS = 7, 0.1, 0.1, 0.01


def mujoco_xml(kp: float = 5.0, kv: float = 0.05) -> str:
    """The MJCF of the capsule chain: link 1 (the head) carries the planar root joints."""
    bodies, closing = "", ""
    for i in range(1, LINKS + 1):
        if i == 1:
            joints = (
                '<joint name="x" type="slide" axis="1 0 0"/><joint name="y" type="slide" axis="0 1 0"/>'
                '<joint name="heading" type="hinge" axis="0 0 1"/>'
            )
            pos = "0 0 0"
        else:
            joints, pos = f'<joint name="joint{i - 1}" type="hinge" axis="0 0 1"/>', f"{-LENGTH} 0 0"
        bodies += (
            f'<body name="link{i}" pos="{pos}">{joints}<geom type="capsule" size="{RADIUS}" '
            f'fromto="{LENGTH / 2} 0 0 {-LENGTH / 2} 0 0" mass="{MASS}"/>'
        )
        closing += "</body>"
    servos = "".join(f'<position joint="joint{i}" kp="{kp}" kv="{kv}"/>' for i in range(1, LINKS))
    return (
        f'<mujoco><option timestep="0.001" integrator="RK4" density="1000" viscosity="0.001" '
        f'gravity="0 0 0"/><worldbody>{bodies}{closing}</worldbody><actuator>{servos}</actuator></mujoco>'
    )


def mujoco_run(stop_time: float) -> tuple[float, float, float, float]:
    """Wall and CPU time, mean speed of the head over the second half, and the worst servo lag (rad)."""
    import mujoco

    start, start_cpu = time.perf_counter(), time.process_time()
    model = mujoco.MjModel.from_xml_string(mujoco_xml())
    data = mujoco.MjData(model)
    amplitude, omega = math.radians(30), 2 * math.pi
    lag = 2 * math.pi / LINKS * np.arange(1, LINKS)
    steps = round(stop_time / model.opt.timestep)
    half = np.zeros(2)
    worst = 0.0
    for k in range(steps):
        data.ctrl[:] = amplitude * np.sin(omega * data.time + lag)  # eq. 3
        mujoco.mj_step(model, data)
        if k == steps // 2:
            half = data.qpos[:2].copy()
            worst = 0.0  # the start-up transient is over
        worst = max(worst, float(np.abs(data.qpos[3:] - data.ctrl).max()))
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    speed = float(np.linalg.norm(data.qpos[:2] - half)) / (stop_time - steps // 2 * model.opt.timestep)
    return wall, cpu, speed, worst


def ours_run(system, settings) -> tuple[float, float, float]:
    start, start_cpu = time.perf_counter(), time.process_time()
    result = simulate(system, settings)
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu
    return wall, cpu, swimming_metrics(result, system).U


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each; the best is kept")
    args = ap.parse_args()
    try:
        import mujoco
    except ImportError:
        raise SystemExit("versus_mujoco: mujoco is not installed; ./venv-run pip install -e '.[bench]'") from None
    swimmer = Swimmer()
    settings = swimmer.settings()
    stop = settings.stop_time
    u_ref = reference_metrics(swimmer, stop).U
    with tempfile.TemporaryDirectory() as tmp:
        system = swimmer.system(Path(tmp))
        simulate(system, replace(settings, stop_time=0.1))  # warm: the first imports
        ours, theirs = [], []
        for _ in range(args.repeat):  # interleaved, so that a load change hits both
            ours.append(ours_run(system, settings))
            theirs.append(mujoco_run(stop))
    wall, u = min(r[0] for r in ours), ours[0][2]
    cpu = min(r[1] for r in ours)
    wall_m, cpu_m = min(r[0] for r in theirs), min(r[1] for r in theirs)
    _, _, speed_m, servo = theirs[0]
    print(f"{stop:g} s simulated; best of {args.repeat}, interleaved; mujoco {mujoco.__version__}")
    print(
        f"simuun ({len(system.components)} FMUs, {swimmer.fluid_coupling} drag, step {settings.step:.4g} s): "
        f"wall {wall:.3f} s "
        f"({stop / wall:.1f}x real time), CPU {cpu:.3f} s ({stop / cpu:.1f}x), U = {u:+.5f} m/s, "
        f"{100 * abs(u / u_ref - 1):.4f} % from the monolithic integration ({u_ref:+.5f} m/s)"
    )
    print(
        f"MuJoCo (RK4 at 1 ms, fluid model, Python loop): wall {wall_m:.3f} s ({stop / wall_m:.1f}x real time), "
        f"CPU {cpu_m:.3f} s ({stop / cpu_m:.1f}x), head speed {speed_m:.4f} m/s, servo lag up to "
        f"{math.degrees(servo):.1f} deg"
    )
    print(f"real-time factor, simuun / MuJoCo: {wall_m / wall:.2f} in wall time, {cpu_m / cpu:.2f} in CPU time")


if __name__ == "__main__":
    main()

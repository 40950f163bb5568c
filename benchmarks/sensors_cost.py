"""Cost per communication step of the sensors FMU against sensor pairs P and wall segments M.

Two levels, both timed in this process on the same walls and link poses (a 7-link body,
0.1 m links, swimming along a corridor whose two walls are zig-zag polylines of M
segments in all; the poses cycle through one period of a travelling wave, so the inputs
change at every call):

1. the physics kernel alone: what ``SensorsSlave.compute_outputs`` computes
   (``rays.pair_rays``, ``rays.ray_distances`` over the 2P rays, the readings and
   whiskers, ``rays.body_clearance``), as a plain function call, for every (P, M) of the
   grid; ratios are against the default sensor array (P = 2) with M = 64, the grid point
   nearest a typical layout's ~100 segments;
2. through the FMU: sensors FMUs built with ``simuun.build.build_fmu`` (P pairs on the
   head), driven through fmpy's ctypes bindings with preallocated buffers, the way
   ``orchestrator.instance`` does: each step sets the 21 link inputs, calls doStep, and
   gets the 4P + 6 outputs. One step computes the kernel once (the outputs, when asked
   for; doStep's contact check reuses their clearance, as the pose has not changed), so
   the FMI overhead is the step's time less the kernel timed alone.

Each figure is the best of ``--repeat`` timed batches, each batch long enough to take
about ``--batch`` seconds.

    ./venv-run python benchmarks/sensors_cost.py [--quick] [--repeat 5] [--batch 0.05]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.sensors.rays import body_clearance, pair_rays, ray_distances
from fmus.sensors.walls import parse_json
from simuun.build import FmuSpec, build_fmu

N_LINKS = 7
LINK_LENGTH = 0.1
KERNEL_PAIRS = (1, 2, 4, 8, 16, 32)
KERNEL_SEGMENTS = (4, 16, 64, 256, 1024, 4096)
FMU_PAIRS = (1, 2, 8, 32)
FMU_SEGMENTS = (4, 64, 1024)
QUICK_KERNEL = ((1, 2, 8, 32), (4, 64, 1024))
QUICK_FMU = ((2, 32), (4, 1024))
BASELINE = (2, 64)
N_POSES = 64


# -- the scene -------------------------------------------------------------------------
def corridor_json(m: int) -> str:
    """Two zig-zag walls of m segments in all, x in [-1, 2], |y| between 0.25 and 0.3."""
    walls = []
    for sign, count in ((1.0, m - m // 2), (-1.0, m // 2)):
        if count == 0:
            continue
        xs = np.linspace(-1.0, 2.0, count + 1)
        ys = sign * (0.25 + 0.05 * (np.arange(count + 1) % 2))
        walls.append(np.column_stack((xs, ys)).round(9).tolist())
    return json.dumps({"walls": walls}, separators=(",", ":"))


def body_poses(n: int = N_POSES) -> np.ndarray:
    """(n, 3, N_LINKS): x, y, theta of each link over one period of a travelling wave;
    link 1 (the head) leads along +x, its centre at x = 0.65."""
    poses = np.empty((n, 3, N_LINKS))
    i = np.arange(N_LINKS)
    for k in range(n):
        theta = 0.4 * np.sin(2 * math.pi * k / n - 0.9 * i)
        # the chain from the head backwards: each centre half a link behind the previous joint
        ex, ey = LINK_LENGTH * np.cos(theta), LINK_LENGTH * np.sin(theta)
        x = 0.65 - np.concatenate(([0.0], np.cumsum(0.5 * (ex[:-1] + ex[1:]))))
        y = -np.concatenate(([0.0], np.cumsum(0.5 * (ey[:-1] + ey[1:]))))
        poses[k] = x, y - y.mean(), theta
    return poses


def defaults(p: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The sensors FMU's default parameters for p pairs on the head: links (0-based),
    angles, ranges, link lengths and widths."""
    links = np.zeros(p, dtype=int)
    angles = 0.5 * math.pi * np.arange(1, p + 1) / p
    return links, angles, np.ones(p), np.full(N_LINKS, LINK_LENGTH), np.zeros(N_LINKS)


# -- timing ----------------------------------------------------------------------------
def per_call(run, repeat: int, batch: float) -> float:
    """Seconds per call of ``run(count)`` (which makes ``count`` calls): the best of
    ``repeat`` batches sized to last about ``batch`` seconds."""
    start = time.perf_counter()
    run(1)
    first = time.perf_counter() - start
    count = max(1, int(batch / max(first, 1e-7)))
    start = time.perf_counter()
    run(count)  # a better estimate of the size, and a warm-up
    count = max(1, int(batch * count / max(time.perf_counter() - start, 1e-9)))
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        run(count)
        best = min(best, time.perf_counter() - start)
    return best / count


# -- level 1: the kernel ---------------------------------------------------------------
def kernel_runner(p: int, segments: np.ndarray, poses: np.ndarray):
    """The physics of ``SensorsSlave.compute_outputs``, without the FMU around it."""
    links, angles, ranges, lengths, widths = defaults(p)
    whisker = 0.05
    both = np.concatenate((ranges, ranges))

    def run(count: int) -> None:
        for k in range(count):
            x, y, theta = poses[k % N_POSES]
            origins, left, right = pair_rays(x, y, theta, links, angles)
            raw = ray_distances(np.vstack((origins, origins)), np.vstack((left, right)), segments, np.inf)
            seen = raw < both
            np.where(seen, raw, both)
            (raw <= whisker).astype(float)
            body_clearance(x, y, theta, lengths, widths, segments)

    return run


def clearance_runner(segments: np.ndarray, poses: np.ndarray):
    lengths, widths = np.full(N_LINKS, LINK_LENGTH), np.zeros(N_LINKS)

    def run(count: int) -> None:
        for k in range(count):
            x, y, theta = poses[k % N_POSES]
            body_clearance(x, y, theta, lengths, widths, segments)

    return run


def check_scene(pairs, sizes, poses) -> str:
    """How many rays see a wall, so the scene is known to exercise the hits."""
    p, m = max(pairs), max(sizes)
    links, angles, ranges, lengths, widths = defaults(p)
    segs = parse_json(corridor_json(m)).segments
    x, y, theta = poses[0]
    origins, left, right = pair_rays(x, y, theta, links, angles)
    raw = ray_distances(np.vstack((origins, origins)), np.vstack((left, right)), segs, np.inf)
    clear, _ = body_clearance(x, y, theta, lengths, widths, segs)
    return (
        f"P={p}, M={m}, first pose: {int(np.sum(raw < 1.0))} of {2 * p} rays see a wall within "
        f"range; body clearance {clear:.3f} m"
    )


def print_matrix(title: str, pairs, sizes, cell, fmt: str) -> None:
    corner = "P \\ M"
    if title:
        print(title)
    print(f"{corner:>7s}" + "".join(f"{m:>10d}" for m in sizes))
    for p in pairs:
        print(f"{p:7d}" + "".join(f"{cell(p, m):>10{fmt}}" for m in sizes))


def kernel_level(pairs, sizes, poses, repeat: int, batch: float) -> dict[tuple[int, int], float]:
    times = {}
    for m in sizes:
        segments = parse_json(corridor_json(m)).segments
        assert len(segments) == m
        for p in pairs:
            times[p, m] = per_call(kernel_runner(p, segments, poses), repeat, batch)
    clearance = {
        m: per_call(clearance_runner(parse_json(corridor_json(m)).segments, poses), repeat, batch) for m in sizes
    }
    print(
        "1. Kernel alone (compute_outputs' physics: pair_rays + ray_distances over 2P rays + "
        "body_clearance), us per call"
    )
    print_matrix("", pairs, sizes, lambda p, m: 1e6 * times[p, m], ".1f")
    print(
        f"{'clear.':>7s}"
        + "".join(f"{1e6 * clearance[m]:>10.1f}" for m in sizes)
        + "   <- body_clearance alone (7 links), us"
    )
    base = BASELINE if BASELINE in times else (min(pairs), min(sizes))
    print()
    print_matrix(
        f"ratio to P={base[0]}, M={base[1]} ({1e6 * times[base]:.1f} us)",
        pairs,
        sizes,
        lambda p, m: times[p, m] / times[base],
        ".2f",
    )
    # a fit of the cost: fixed + per segment (the clearance, P-free) + per ray-segment pair
    rows = [(1.0, m, 2 * p * m) for p, m in times]
    coef, *_ = np.linalg.lstsq(np.array(rows), np.array(list(times.values())), rcond=None)
    misfit = {key: float(np.dot(r, coef)) / t - 1 for key, r, t in zip(times, rows, times.values())}
    worst = max(misfit, key=lambda key: abs(misfit[key]))
    print(
        f"fit: {1e6 * coef[0]:.1f} us + {1e9 * coef[1]:.1f} ns per segment + {1e9 * coef[2]:.2f} ns per "
        f"ray-segment pair (2P*M); worst misfit {100 * misfit[worst]:+.0f}% at P={worst[0]}, M={worst[1]}"
    )
    return times


# -- level 2: through the FMU ----------------------------------------------------------
class SensorsInstance:
    """One FMU instance with preallocated buffers, as ``orchestrator.instance`` does: by
    default a sensors FMU given ``walls``, its inputs the links' x, y, theta; or any FMU
    given the string parameters ``strings`` and stepped with the inputs ``inputs``."""

    def __init__(
        self,
        path: Path,
        unzip: Path,
        walls: str | None,
        name: str,
        strings: dict[str, str] | None = None,
        inputs: list[str] | None = None,
    ):
        md = read_model_description(str(path))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(
            guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name
        )
        self.fmu.instantiate()
        for key, value in ({"walls": walls} if strings is None else strings).items():
            self.fmu.setString([vr[key]], [value])
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        names = inputs or [f"link[{i}].{q}" for q in ("x", "y", "theta") for i in range(1, N_LINKS + 1)]
        inputs = [vr[n] for n in names]
        outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
        self.n_in, self.n_out = len(inputs), len(outputs)
        self.vr_in = (ctypes.c_uint32 * self.n_in)(*inputs)
        self.vr_out = (ctypes.c_uint32 * self.n_out)(*outputs)
        self.inputs, self.outputs = np.zeros(self.n_in), np.zeros(self.n_out)
        dbl = ctypes.POINTER(ctypes.c_double)
        self.p_in, self.p_out = self.inputs.ctypes.data_as(dbl), self.outputs.ctypes.data_as(dbl)
        f = self.fmu._functions
        self.set_real, self.get_real, self.do_step = f["fmi2SetReal"], f["fmi2GetReal"], f["fmi2DoStep"]
        self.t = 0.0

    def runner(self, poses: np.ndarray):
        """Steps through ``poses``, one row of inputs each (x[1..7], y[1..7], theta[1..7] for
        the sensors; any array whose rows flatten to the inputs' order)."""
        rows = poses.reshape(len(poses), -1)
        h = 0.01
        c, set_real, get_real, do_step = self.fmu.component, self.set_real, self.get_real, self.do_step

        def run(count: int) -> None:
            for k in range(count):
                self.inputs[:] = rows[k % N_POSES]
                status = set_real(c, self.vr_in, self.n_in, self.p_in)
                status |= do_step(c, ctypes.c_double(self.t), ctypes.c_double(h), 1)
                status |= get_real(c, self.vr_out, self.n_out, self.p_out)
                if status > 1:
                    raise RuntimeError(f"an FMI call failed (status {status}) at t={self.t:g}")
                self.t += h

        return run

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def fmu_level(pairs, sizes, poses, repeat: int, batch: float, folder: Path) -> None:
    print(
        "2. Through the FMU (set 21 inputs + doStep + get 4P+6 outputs), us per step; physics = the kernel, timed alone"
    )
    header = (
        f"{'P':>4s} {'M':>6s} {'FMU us/step':>12s} {'physics us':>11s} {'overhead us':>12s} "
        f"{'FMU/physics':>12s} {'overhead %':>11s}"
    )
    print(header)
    print("-" * len(header))
    overheads = []
    for p in pairs:
        path = build_fmu(FmuSpec("sensors", N_LINKS, sensors=(1,) * p), folder)
        unzip = Path(extract(str(path), str(folder / f"unzip{p}")))
        for m in sizes:
            walls = corridor_json(m)
            segments = parse_json(walls).segments
            inst = SensorsInstance(path, unzip, walls, f"sensors_{p}_{m}")
            try:
                fmu = per_call(inst.runner(poses), repeat, batch)
                expected = 4 * p + 6
                if inst.n_out != expected or not np.all(np.isfinite(inst.outputs)):
                    raise RuntimeError(f"unexpected outputs from the FMU: {inst.outputs}")
            finally:
                inst.free()
            physics = per_call(kernel_runner(p, segments, poses), repeat, batch)
            overheads.append((p, m, fmu - physics))
            print(
                f"{p:4d} {m:6d} {1e6 * fmu:12.1f} {1e6 * physics:11.1f} {1e6 * (fmu - physics):12.1f} "
                f"{fmu / physics:12.2f} {100 * (fmu - physics) / fmu:10.0f}%"
            )
    values = np.array([o for _, _, o in overheads])
    print(
        f"FMI overhead per step: median {1e6 * np.median(values):.1f} us "
        f"(range {1e6 * values.min():.1f} to {1e6 * values.max():.1f} us)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smaller grid (for a smoke run)")
    ap.add_argument("--repeat", type=int, default=5, help="timed batches per figure; the best is kept")
    ap.add_argument("--batch", type=float, default=0.05, help="seconds per timed batch")
    args = ap.parse_args()
    kernel_grid = QUICK_KERNEL if args.quick else (KERNEL_PAIRS, KERNEL_SEGMENTS)
    fmu_grid = QUICK_FMU if args.quick else (FMU_PAIRS, FMU_SEGMENTS)
    poses = body_poses()
    start = time.perf_counter()
    print(
        f"{N_LINKS}-link body ({LINK_LENGTH:g} m links) in a corridor of two zig-zag walls of M segments "
        f"in all; pairs on the head at the FMU's default angles, range 1 m; best of {args.repeat} "
        f"batches of ~{args.batch:g} s"
    )
    print(check_scene(*kernel_grid, poses))
    print()
    kernel_level(*kernel_grid, poses, args.repeat, args.batch)
    print()
    with tempfile.TemporaryDirectory(prefix="sensors_cost_") as tmp:
        fmu_level(*fmu_grid, poses, args.repeat, args.batch, Path(tmp))
    print(f"\n{time.perf_counter() - start:.1f} s in all")


if __name__ == "__main__":
    main()

"""Cost per communication step of the wall contact (solid walls) beside the sensors'.

The scene of ``benchmarks/sensors_cost.py``: a 7-link body swimming along a corridor of
two zig-zag walls of M segments in all, its poses cycling through one wave period. Two
corridors: the sensors' own (|y| from 0.25 to 0.3 m: the body touches no wall), and one
squeezed to |y| from 0.01 to 0.06 m, where several links overlap a wall at every pose.

1. Kernels alone, us per call: the contact (``WallContact.remember`` at the step's start
   and ``WallContact.forces``), the fluid drag (``forces.point_drag``), and the sensors'
   physics at the report's P = 2 pairs (as in sensors_cost.py).
2. Through the FMU (set the inputs, doStep, get the outputs, through fmpy's ctypes calls):
   the environment FMU (drag and contact) against the drag FMU alone, at M = 64.

    ./venv-run python benchmarks/contact_cost.py [--repeat 5] [--batch 0.05]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract
from sensors_cost import (
    LINK_LENGTH,
    N_LINKS,
    N_POSES,
    SensorsInstance,
    body_poses,
    corridor_json,
    kernel_runner,
    per_call,
)

from fmus.drag_model.contact import WallContact, continued_ends
from fmus.drag_model.forces import point_drag
from fmus.sensors.walls import parse_json
from simuun.build import FmuSpec, build_fmu

SEGMENTS = (4, 64, 1024)
WIDTH, MASS = 0.035, 0.1
SQUEEZE = 0.24  # m taken off each wall's |y|: from 0.25-0.3 to 0.01-0.06


def squeezed_json(m: int) -> str:
    layout = json.loads(corridor_json(m))
    walls = [[[x, y - np.sign(y) * SQUEEZE] for x, y in wall] for wall in layout["walls"]]
    return json.dumps({"walls": walls})


def velocities(poses: np.ndarray) -> np.ndarray:
    """(n, 3, N_LINKS): vx, vy, omega of the poses' wave at 1 Hz (central differences)."""
    h = 1.0 / len(poses)
    return (np.roll(poses, -1, axis=0) - np.roll(poses, 1, axis=0)) / (2 * h)


def contact_runner(walls: str, poses: np.ndarray, rates: np.ndarray, touching: list[int]):
    layout = parse_json(walls)
    contact = WallContact(
        layout.segments,
        continued_ends(layout.walls),
        [LINK_LENGTH] * N_LINKS,
        [WIDTH] * N_LINKS,
        1.0e4,
        10.0,
        0.3,
        MASS,
        0.5,
    )

    def run(count: int) -> None:
        for k in range(count):
            x, y, theta = poses[k % N_POSES]
            vx, vy, omega = rates[k % N_POSES]
            contact.remember(x, y, theta)
            c = contact.forces(x, y, theta, vx, vy, omega, 0.01)
            touching.append(int(c.count.sum()))

    return run


def drag_runner(poses: np.ndarray, rates: np.ndarray):
    def run(count: int) -> None:
        for k in range(count):
            theta = poses[k % N_POSES][2]
            vx, vy, _ = rates[k % N_POSES]
            point_drag(theta, np.column_stack((vx, vy)), 1.0, 10.0)

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed batches per figure; the best is kept")
    ap.add_argument("--batch", type=float, default=0.05, help="seconds per timed batch")
    args = ap.parse_args()
    poses = body_poses()
    rates = velocities(poses)
    start = time.perf_counter()
    print(
        f"{N_LINKS}-link body ({LINK_LENGTH:g} m links, {WIDTH:g} m wide) along a zig-zag corridor of M "
        f"segments; best of {args.repeat} batches of ~{args.batch:g} s"
    )
    print("1. Kernels alone, us per step")
    header = (
        f"{'M':>6s} {'contact free':>13s} {'contact touching':>17s} {'(contacts)':>11s} {'drag':>7s} "
        f"{'sensors P=2':>12s}"
    )
    print(header)
    print("-" * len(header))
    drag = per_call(drag_runner(poses, rates), args.repeat, args.batch)
    for m in SEGMENTS:
        free_counts, touch_counts = [], []
        free = per_call(contact_runner(corridor_json(m), poses, rates, free_counts), args.repeat, args.batch)
        touch = per_call(contact_runner(squeezed_json(m), poses, rates, touch_counts), args.repeat, args.batch)
        if max(free_counts) != 0 or min(touch_counts) == 0:
            raise RuntimeError("the scenes do not touch as described")
        sensors = per_call(kernel_runner(2, parse_json(corridor_json(m)).segments, poses), args.repeat, args.batch)
        print(
            f"{m:6d} {1e6 * free:13.1f} {1e6 * touch:17.1f} {np.mean(touch_counts):11.1f} {1e6 * drag:7.1f} "
            f"{1e6 * sensors:12.1f}"
        )
    print()
    print("2. Through the FMU at M = 64 (set inputs + doStep + get outputs), us per step")
    with tempfile.TemporaryDirectory(prefix="contact_cost_") as tmp:
        folder = Path(tmp)
        pose_names = [f"link[{i}].{q}" for i in range(1, N_LINKS + 1) for q in ("x", "y", "theta", "vx", "vy", "omega")]
        rows = np.stack([np.column_stack((p[0], p[1], p[2], r[0], r[1], r[2])).ravel() for p, r in zip(poses, rates)])
        drag_names = [f"link[{i}].{q}" for i in range(1, N_LINKS + 1) for q in ("theta", "vx", "vy", "omega")]
        drag_rows = np.stack([np.column_stack((p[2], r[0], r[1], r[2])).ravel() for p, r in zip(poses, rates)])
        cases = [
            ("drag FMU", "drag_model", {}, drag_names, drag_rows),
            ("environment, no walls", "environment", {}, pose_names, rows),
            ("environment, free", "environment", {"walls": corridor_json(64)}, pose_names, rows),
            ("environment, touching", "environment", {"walls": squeezed_json(64)}, pose_names, rows),
        ]
        for label, kind, strings, names, data in cases:
            path = build_fmu(FmuSpec(kind, N_LINKS), folder)
            unzip = Path(extract(str(path), str(folder / f"unzip_{label.replace(' ', '_').replace(',', '')}")))
            inst = SensorsInstance(path, unzip, None, kind, strings, names)
            try:
                cost = per_call(inst.runner(data), args.repeat, args.batch)
            finally:
                inst.free()
            print(f"{label:>24s} {1e6 * cost:8.1f}")
    print(f"\n{time.perf_counter() - start:.1f} s in all")


if __name__ == "__main__":
    main()

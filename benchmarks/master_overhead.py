"""The master's own cost per step and per connection, with trivial FMUs.

Two pass-through FMUs with N Real inputs and N outputs each (``y_i`` holds ``u_i``, no
feedthrough) are wired in a ring of 2N connections. The floor is a hand-written loop
making the same FMI calls through ctypes with nothing else (doStep, then one
getReal and one setReal per FMU per step); the master's overhead is the rest of the
time ``orchestrator.simulate`` spends in its stepping loop, fitted as
``a + b * connections`` per step.

Only the stepping loop is timed (``_Master.run_fixed``, wrapped here): unpacking,
loading and initialising the FMUs vary by tens of milliseconds from run to run, which
spread over the steps used to swamp the per-connection figure. Times are the process's
CPU time (the FMUs run in this process), which another program's load on a shared
machine disturbs far less than wall time; floor and master runs alternate, and the best
of ``--repeat`` of each is kept.

The FMUs are pythonfmu ones by default, as simuun's own are. Their Python side costs
about 0.2 ms per call at N = 1000, and its scatter under load hides a per-connection
cost of a few nanoseconds; ``--fmu c`` runs the same ring with a C pass-through (the
tests' C stand-in slave, ``tests/orchestrator/foreign/c/fmi2_slave.h``, compiled with
gcc), whose calls cost next to nothing, so that what is left is the master's.

``--extrapolation linear`` (``simuun swim``'s coupling) has the master predict every input,
sending them again at each step's start: the floor is then the same calls plus one more
setReal per FMU per step.

    ./venv-run python benchmarks/master_overhead.py [--steps 2000] [--repeat 7] [--fmu python|c]
        [--extrapolation constant|linear|quadratic]
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from orchestrator import master
from orchestrator.settings import MasterSettings
from orchestrator.system import System
from simuun.build import build_script_fmu, set_output_dependencies

# issue 14's target: half the master's cost per step measured before it (12.8 us + 7.4 ns)
TARGET_PER_STEP, TARGET_PER_CONNECTION = 6.4e-6, 3.7e-9

PASS_THROUGH = """
import numpy as np
from pythonfmu import Fmi2Slave, Fmi2Causality, Real

N = {n}

class PassThrough{n}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = np.zeros(2 * N)
        for i in range(N):
            self.register_variable(Real(f"u[{{i + 1}}]", causality=Fmi2Causality.input,
                                        getter=lambda i=i: 0.0, setter=lambda v: None))
        for i in range(N):
            self.register_variable(Real(f"y[{{i + 1}}]", causality=Fmi2Causality.output,
                                        getter=lambda i=i: 0.0))

    # vectorised like our own slaves, so the FMU's side is as cheap as pythonfmu allows
    def get_real(self, vrs):
        return self.values[vrs].tolist()

    def set_real(self, vrs, values):
        self.values[np.asarray(vrs)] = values

    def do_step(self, t, h):
        self.values[N:] = self.values[:N] + 1.0
        return True
"""


TESTS = Path(__file__).resolve().parent.parent / "tests"

C_PASS_THROUGH = """#define MODEL_GUID "{{5a1d7e0c-3b9f-4c2a-8e61-0f4d2b7c9a{n:02x}}}"
#define N {n}
#define N_REAL (2 * N)
#define N_INTEGER 1
#define N_BOOLEAN 1
#define N_STRING 1

#include "fmi2_slave.h"

static void model_reset(State *s) {{ memset(s->r, 0, sizeof s->r); }}
static const char *model_initialize(State *s) {{ (void)s; return NULL; }}
static void model_calculate(State *s) {{ (void)s; }}
static const char *model_do_step(State *s, double t, double h) {{
    (void)t; (void)h;
    for (int k = 0; k < N; k++) s->r[N + k] = s->r[k] + 1.0;
    return NULL;
}}
"""


def c_model_description(n: int) -> str:
    variables = [
        f'<ScalarVariable name="u[{i + 1}]" valueReference="{i}" causality="input"><Real start="0"/></ScalarVariable>'
        for i in range(n)
    ]
    variables += [
        f'<ScalarVariable name="y[{i + 1}]" valueReference="{n + i}" causality="output" '
        'initial="calculated"><Real/></ScalarVariable>'
        for i in range(n)
    ]
    outputs = "".join(f'<Unknown index="{n + i + 1}" dependencies=""/>' for i in range(n))
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" '
        f'modelName="PassThrough{n}" guid="{{5a1d7e0c-3b9f-4c2a-8e61-0f4d2b7c9a{n:02x}}}">'
        f'<CoSimulation modelIdentifier="PassThrough{n}" canHandleVariableCommunicationStepSize="true">'
        f'<SourceFiles><File name="pass_through.c"/></SourceFiles></CoSimulation>'
        f"<ModelVariables>{''.join(variables)}</ModelVariables>"
        f"<ModelStructure><Outputs>{outputs}</Outputs></ModelStructure></fmiModelDescription>\n"
    )


def fmu_for(n: int, folder: Path, kind: str = "python") -> Path:
    """The pass-through FMU of ``n`` values; a C one is compiled with its build's chatter
    (cmake's) kept off the table."""
    if kind == "python":
        path = build_script_fmu(PASS_THROUGH.format(n=n), folder / str(n))
        return set_output_dependencies(path, {f"y[{i}]": [] for i in range(1, n + 1)})
    sys.path.insert(0, str(TESTS))
    from conftest import FOREIGN, build_c_fmu  # the tests' build of their C stand-ins

    source = folder / "c" / f"pass{n}"
    source.mkdir(parents=True)
    shutil.copy(FOREIGN / "c" / "fmi2_slave.h", source.parent)
    (source / "pass_through.c").write_text(C_PASS_THROUGH.format(n=n))
    (source / "modelDescription.xml").write_text(c_model_description(n))
    sys.stdout.flush()
    stdout = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            return build_c_fmu(source, f"PassThrough{n}", folder)
    finally:
        os.dup2(stdout, 1)
        os.close(stdout)


def floor_loop(path: Path, n: int, steps: int, folder: Path, predicting: bool = False) -> float:
    """The same FMI calls, made directly: the cost no master can avoid."""
    md = read_model_description(str(path))
    fmus = []
    for k in range(2):
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(path), str(folder / f"floor{k}")),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=f"f{k}",
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmus.append(fmu)
    vr_u = (ctypes.c_uint32 * n)(*range(n))
    vr_y = (ctypes.c_uint32 * n)(*range(n, 2 * n))
    buf = [np.zeros(n), np.zeros(n)]
    ptr = [b.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for b in buf]
    calls = [f._functions for f in fmus]
    start = time.process_time()
    for k in range(steps):
        for f, c in zip(fmus, calls):
            c["fmi2DoStep"](f.component, ctypes.c_double(k * 0.01), ctypes.c_double(0.01), 1)
        for i, (f, c) in enumerate(zip(fmus, calls)):
            c["fmi2GetReal"](f.component, vr_y, n, ptr[i])
        for i, (f, c) in enumerate(zip(fmus, calls)):
            c["fmi2SetReal"](f.component, vr_u, n, ptr[1 - i])
            if predicting:  # the predicted inputs, sent again before the next doStep
                c["fmi2SetReal"](f.component, vr_u, n, ptr[1 - i])
    wall = time.process_time() - start
    for f in fmus:
        f.terminate()
        f.freeInstance()
    return wall


def ring(path: Path) -> System:
    s = System("ring")
    s.add_component("a", path)
    s.add_component("b", path)
    s.connect("a.y[*]", "b.u[*]")
    s.connect("b.y[*]", "a.u[*]")
    return s


def master_run(system: System, steps: int, extrapolation: str = "constant") -> float:
    """CPU time ``simulate`` spends in its loop over the steps (the results' last row included)."""
    timed: list[float] = []
    run_fixed = master._Master.run_fixed

    def timed_run(self, progress) -> None:
        start = time.process_time()
        run_fixed(self, progress)
        timed.append(time.process_time() - start)

    settings = MasterSettings(
        stop_time=steps * 0.01, step=0.01, output_interval=steps * 0.01, extrapolation=extrapolation
    )
    master._Master.run_fixed = timed_run
    try:
        master.simulate(system, settings, output=["a.y[1]"])
    finally:
        master._Master.run_fixed = run_fixed
    return timed[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="communication steps per run")
    ap.add_argument("--repeat", type=int, default=7, help="runs of each; the best is kept")
    ap.add_argument(
        "--fmu",
        choices=("python", "c"),
        default="python",
        help="pass-through FMUs made with pythonfmu (simuun's kind) or in C (calls that cost "
        "next to nothing, needs gcc)",
    )
    ap.add_argument(
        "--extrapolation",
        choices=("constant", "linear", "quadratic"),
        default="constant",
        help="how the master holds the inputs over a step; other than constant, it predicts them all",
    )
    args = ap.parse_args()
    sizes = (1, 10, 100, 1000)
    print(
        f"{args.steps} steps; two {args.fmu} pass-through FMUs in a ring of 2N connections, {args.extrapolation} "
        f"extrapolation; CPU time of the stepping loop, best of {args.repeat}"
    )
    print(f"{'N':>6s} {'connections':>12s} {'floor us/step':>14s} {'master us/step':>15s} {'overhead us/step':>17s}")
    overheads = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in sizes:
            path = fmu_for(n, tmp, args.fmu)
            system = ring(path)
            master_run(system, 50)  # warm-up: imports and first loads
            floor = full = float("inf")
            for k in range(args.repeat):
                floor = min(
                    floor,
                    floor_loop(path, n, args.steps, tmp / f"w{n}{k}", args.extrapolation != "constant") / args.steps,
                )
                full = min(full, master_run(system, args.steps, args.extrapolation) / args.steps)
            overheads.append(full - floor)
            print(f"{n:6d} {2 * n:12d} {1e6 * floor:14.1f} {1e6 * full:15.1f} {1e6 * (full - floor):17.1f}")
    slope, intercept = np.polyfit([2 * n for n in sizes], overheads, 1)
    print(
        f"\nmaster overhead: {1e6 * intercept:.1f} us per step + {1e9 * slope:.1f} ns per connection "
        f"(target: at most {1e6 * TARGET_PER_STEP:.1f} us + {1e9 * TARGET_PER_CONNECTION:.1f} ns; "
        f"{'met' if intercept <= TARGET_PER_STEP and slope <= TARGET_PER_CONNECTION else 'not met'})"
    )


if __name__ == "__main__":
    main()

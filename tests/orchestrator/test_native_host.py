"""Our FMUs in a host that is not Python: a small FMI 2.0 importer in C (tests/orchestrator/hosts/fmi_host.c).

The host is compiled with gcc and run as a subprocess, the way a user of a C or Rust tool
runs our FMUs. pythonfmu's binary needs libpython's symbols, and a non-Python host
provides them as pythonfmu documents, by preloading the shared libpython:

    LD_PRELOAD=$LIBDIR/$LDLIBRARY          (sysconfig of the Python the FMUs are built with;
                                            here /root/.pyenv/versions/3.11.7/lib/libpython3.11.so)
    PYTHONPATH=<that Python's site-packages>   (the embedded interpreter starts from the base
                                            installation, not the venv, so it finds numpy only there)

(or the host dlopen()s libpython with RTLD_GLOBAL itself: ``--libpython``). Each FMU must
give exactly fmpy's outputs and the host must exit with code 0 after freeing the instances.

That exit used to abort ("free(): corrupted unsorted chunks" in numpy's bundled
libgfortran): pythonfmu 0.7.0's wrapper releases its global interpreter state twice at
process exit, the second time in freed memory (see ``fmus.workarounds.guard_interpreter_exit``,
the fix). Whether the stray write aborts depends on the heap layout, so the strict checks
below run the host with ``GLIBC_TUNABLES=glibc.malloc.mmap_threshold=0``: every heap block
then gets its own mapping that is unmapped when freed, and the stray write faults
(SIGSEGV) every time, with or without numpy; a plain pythonfmu FMU shows it does.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import host_env, libpython
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from simuun.build import FmuSpec, build_fmu, build_swimmer_fmus

HOST_SOURCE = Path(__file__).resolve().parent / "hosts" / "fmi_host.c"
FMI_HEADERS = Path(fmpy.__file__).resolve().parent / "c-code"  # fmi2Functions.h and friends
STRICT_HEAP = "glibc.malloc.mmap_threshold=0"
STEPS, STEP = 30, 0.01
# what a crash at exit leaves on stderr (glibc's malloc checks, faults, Python's fatal errors)
CRASH = re.compile(r"abort|corrupt|free\(\)|double free|segmentation|fatal python", re.IGNORECASE)


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.fail("gcc is needed to build the C FMI host tests/orchestrator/hosts/fmi_host.c (apt-get install gcc)")
    exe = tmp_path_factory.mktemp("host") / "fmi_host"
    proc = subprocess.run(
        [
            gcc,
            "-std=c11",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            f"-I{FMI_HEADERS}",
            str(HOST_SOURCE),
            "-o",
            str(exe),
            "-ldl",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, f"compiling {HOST_SOURCE.name} failed:\n{proc.stderr}"
    return exe


class Case:
    """One FMU, extracted, with start values, an input table and the outputs to compare."""

    def __init__(
        self,
        fmu: Path,
        folder: Path,
        sets: dict[str, float],
        inputs: dict[str, np.ndarray],
        outputs: list[str] | None = None,
    ):
        self.fmu = fmu
        self.dir = Path(extract(str(fmu), str(folder)))
        self.md = read_model_description(str(self.dir))
        vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.sets = {vr[k]: v for k, v in sets.items()}
        self.in_vrs = [vr[k] for k in inputs]
        self.table = np.column_stack(list(inputs.values())) if inputs else np.zeros((STEPS, 0))
        if outputs is None:
            outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.out_vrs = [vr[k] for k in outputs]
        self.table_file = folder.with_suffix(".inputs.csv")
        # repr round-trips, so the C host's strtod reads exactly these doubles
        self.table_file.write_text("".join(",".join(repr(float(x)) for x in row) + "\n" for row in self.table))

    def args(self, instances: int = 1) -> list[str]:
        a = ["--fmu", str(self.dir), "--instances", str(instances)]
        for vr, value in self.sets.items():
            a += ["--set", f"{vr}={value!r}"]
        if self.in_vrs:
            a += ["--inputs", ",".join(map(str, self.in_vrs)), "--table", str(self.table_file)]
        return a + ["--outputs", ",".join(map(str, self.out_vrs))]

    def fmpy_reference(self) -> np.ndarray:
        """The same run driven by fmpy in this process: time and outputs per communication point."""
        fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=str(self.dir),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="reference",
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        if self.sets:
            fmu.setReal(list(self.sets), list(self.sets.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        rows = []
        for n in range(STEPS + 1):
            t = 0.0 + n * STEP
            rows.append([t, *fmu.getReal(self.out_vrs)])
            if n == STEPS:
                break
            if self.in_vrs:
                fmu.setReal(self.in_vrs, list(self.table[n]))
            fmu.doStep(t, STEP)
        fmu.terminate()
        fmu.freeInstance()
        return np.array(rows)


def run_host(host: Path, cases: list[Case], *extra: str, instances: int = 1, env: dict | None = None):
    cmd = [str(host), "--steps", str(STEPS), "--step", repr(STEP), *extra]
    for case in cases:
        cmd += case.args(instances)
    return subprocess.run(cmd, env=env if env is not None else host_env(), capture_output=True, text=True, timeout=60)


def assert_clean_exit(proc: subprocess.CompletedProcess) -> None:
    assert proc.returncode == 0, (
        f"host exited with {proc.returncode} ({_signal_name(proc.returncode)}):\n{proc.stderr[-3000:]}"
    )
    assert not CRASH.search(proc.stderr), proc.stderr[-3000:]
    assert "terminated and freed" in proc.stderr


def assert_matches_fmpy(proc: subprocess.CompletedProcess, cases: list[Case]) -> None:
    got = np.array([[float(x) for x in line.split(",")] for line in proc.stdout.splitlines()])
    expected = np.hstack([cases[0].fmpy_reference()] + [c.fmpy_reference()[:, 1:] for c in cases[1:]])
    assert got.shape == expected.shape == (STEPS + 1, 1 + sum(len(c.out_vrs) for c in cases))
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
    assert np.ptp(got[:, 1:], axis=0).max() > 1e-3  # the run did something


def _signal_name(code: int) -> str:
    try:
        return signal.Signals(-code).name
    except ValueError:
        return "exit code"


# --- the cases ---------------------------------------------------------------------------

T = np.arange(STEPS) * STEP
LINKS = np.arange(1, 8)


def link_motion(speed: float) -> dict[str, np.ndarray]:
    """Inputs of an environment FMU: every link turning and moving at up to ``speed`` m/s."""
    inputs = {}
    for i in LINKS:
        inputs[f"link[{i}].theta"] = 0.5 * np.sin(2 * T + i)
        inputs[f"link[{i}].vx"] = speed * np.cos(3 * T + i)
        inputs[f"link[{i}].vy"] = -0.5 * speed * np.sin(4 * T - i)
        inputs[f"link[{i}].omega"] = 0.3 * np.cos(T * i)
    return inputs


@pytest.fixture(scope="module")
def swimmer(tmp_path_factory) -> dict[str, Case]:
    folder = tmp_path_factory.mktemp("native")
    fmus = build_swimmer_fmus(7, folder / "fmus")
    wave = 2 * np.pi * 1.2 * T[:, None] + LINKS[:6] * 0.9
    gait = Case(
        fmus["gait"],
        folder / "gait",
        {"frequency": 1.2, "offset": 0.05},
        {"amplitude_in": 0.1 * np.sin(3 * T), "frequency_in": 0.2 * T, "offset_in": 0.02 * np.cos(5 * T)},
    )
    body_inputs = {}
    for i in range(1, 7):  # joint motion as a gait gives it, and small loads on every link
        body_inputs[f"joint[{i}].angle_ref"] = 0.4 * np.sin(wave[:, i - 1])
        body_inputs[f"joint[{i}].rate_ref"] = 0.4 * 2 * np.pi * 1.2 * np.cos(wave[:, i - 1])
        body_inputs[f"joint[{i}].acceleration_ref"] = -0.4 * (2 * np.pi * 1.2) ** 2 * np.sin(wave[:, i - 1])
    for i in LINKS:
        body_inputs[f"link[{i}].fx"] = -0.02 * np.cos(4 * T + i)
        body_inputs[f"link[{i}].fy"] = 0.03 * np.sin(3 * T + i)
    body = Case(fmus["body_chain"], folder / "body", {"link[1].mass": 0.15}, body_inputs)
    drag = Case(fmus["drag_model"], folder / "drag", {"lambda_t": 1.0, "lambda_n": 10.0}, link_motion(0.2))
    return {"gait": gait, "body_chain": body, "drag_model": drag}


@pytest.fixture(scope="module")
def ground(tmp_path_factory) -> Case:
    """The friction FMU, its link inputs slow enough to pass through stiction and back."""
    folder = tmp_path_factory.mktemp("native_friction")
    return Case(
        build_fmu(FmuSpec("friction", 7), folder / "fmus"),
        folder / "friction",
        {"mu_n": 0.5, "link[2].mass": 0.2},
        link_motion(0.02),
    )


TRIVIAL = """
import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Real
{guard_import}

class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        {guard_call}
        self.u = 0.5
        self.y = 0.0
        self.z = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("z", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        t = current_time + step_size
        self.y = float(np.sin(t) * self.u)
        self.z = float(np.linalg.solve([[2.0, 1.0], [1.0, 3.0]], [self.u, t])[1])  # LAPACK
        return True
"""


def trivial_fmu(folder: Path, guarded: bool) -> Path:
    """A plain pythonfmu FMU that imports numpy; ``guarded``: its slave calls our fix."""
    from pythonfmu import FmuBuilder

    name = "NativeHostGuarded" if guarded else "NativeHostPlain"
    folder.mkdir(parents=True, exist_ok=True)
    project = []
    if guarded:  # ship fmus/workarounds.py inside the FMU under a module name of its own
        guard = folder / "native_host_guard.py"
        shutil.copy(Path(__file__).resolve().parents[2] / "fmus" / "workarounds.py", guard)
        project = [guard]
    script = folder / f"native_host_{name.lower()}.py"
    script.write_text(
        textwrap.dedent(TRIVIAL).format(
            name=name,
            guard_import="from native_host_guard import guard_interpreter_exit" if guarded else "",
            guard_call="guard_interpreter_exit(self.resources)" if guarded else "pass",
        )
    )
    saved = list(sys.path)
    try:
        return FmuBuilder.build_FMU(script, dest=folder, project_files=project)
    finally:
        sys.path[:] = saved
        for module in (script.stem, "native_host_guard"):
            sys.modules.pop(module, None)


@pytest.fixture(scope="module")
def trivial(tmp_path_factory) -> dict[str, Case]:
    folder = tmp_path_factory.mktemp("trivial")
    u = {"u": 0.5 + 0.3 * np.cos(7 * T)}
    return {
        kind: Case(trivial_fmu(folder / kind, kind == "guarded"), folder / f"{kind}_x", {}, u)
        for kind in ("plain", "guarded")
    }


# --- the tests -----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["gait", "body_chain", "drag_model", "friction"])
def test_each_fmu_in_the_c_host_matches_fmpy_and_exits_cleanly(host, swimmer, ground, kind):
    """Two instances at once (pythonfmu's second-instance trap), libraries dlclose()d after."""
    case = ground if kind == "friction" else swimmer[kind]
    proc = run_host(host, [case], instances=2)
    assert_clean_exit(proc)
    assert_matches_fmpy(proc, [case])


def test_all_three_in_one_host_process_libpython_dlopened_and_libraries_kept(host, swimmer):
    """libpython dlopen()ed RTLD_GLOBAL by the host instead of LD_PRELOAD; no dlclose."""
    cases = list(swimmer.values())
    proc = run_host(host, cases, "--libpython", str(libpython()), "--no-dlclose", env=host_env(preload=False))
    assert_clean_exit(proc)
    assert_matches_fmpy(proc, cases)


@pytest.mark.parametrize("keep", [False, True], ids=["dlclose", "no-dlclose"])
def test_exit_survives_a_strict_heap(host, swimmer, trivial, keep):
    """With freed memory unmapped at once, a write into it at exit faults every time."""
    cases = [*swimmer.values(), trivial["guarded"]]
    proc = run_host(host, cases, *(["--no-dlclose"] if keep else []), env=host_env(tunables=STRICT_HEAP))
    assert_clean_exit(proc)
    assert_matches_fmpy(proc, cases)


def test_plain_pythonfmu_fmu_writes_into_freed_memory_at_exit(host, trivial):
    """The failure mode the guard removes: pythonfmu 0.7.0's own exit, without our fix.

    All its outputs come out right, then the second release of the wrapper's interpreter
    state in ``finalizePythonInterpreter`` (run by ``_dl_fini``) touches the freed block.
    In a normal heap this may pass unnoticed or abort in libgfortran's exit handler; in
    the strict heap it faults. If this ever exits cleanly, pythonfmu has fixed its
    wrapper and ``guard_interpreter_exit`` can go.
    """
    proc = run_host(host, [trivial["plain"]], env=host_env(tunables=STRICT_HEAP))
    assert proc.returncode == -signal.SIGSEGV, (proc.returncode, proc.stderr[-2000:])
    assert "terminated and freed" in proc.stderr  # it got through freeing; exit() crashed
    assert_matches_fmpy(proc, [trivial["plain"]])


def test_guarded_trivial_numpy_fmu_in_the_c_host(host, trivial):
    proc = run_host(host, [trivial["guarded"]], instances=3)
    assert_clean_exit(proc)
    assert_matches_fmpy(proc, [trivial["guarded"]])


def test_a_python_host_exits_cleanly_too(swimmer, trivial):
    """fmpy's process had the same stray write at exit, silently (the wrapper frees its
    unused interpreter state twice); in the strict heap it would fault."""
    code = "import sys, fmpy\nfor p in sys.argv[1:]: fmpy.simulate_fmu(p, stop_time=0.05, output_interval=0.01)"
    fmus = [str(c.fmu) for c in (*swimmer.values(), trivial["guarded"])]
    env = dict(os.environ, GLIBC_TUNABLES=STRICT_HEAP)
    proc = subprocess.run([sys.executable, "-c", code, *fmus], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    plain = subprocess.run(
        [sys.executable, "-c", code, str(trivial["plain"].fmu)], env=env, capture_output=True, text=True, timeout=60
    )
    assert plain.returncode == -signal.SIGSEGV, (plain.returncode, plain.stderr[-2000:])

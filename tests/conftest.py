"""Shared fixtures: FMUs are built once per test session into a temporary folder."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import time
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.util import create_zip_archive

from simuun.build import FmuSpec, build_fmu, build_swimmer_fmus

# stand-ins for other tools' FMUs (tests/orchestrator/foreign/README.md tells what each is)
FOREIGN = Path(__file__).resolve().parent / "orchestrator" / "foreign"


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def swimmer7(fmu_dir) -> dict[str, Path]:
    return build_swimmer_fmus(7, fmu_dir)


@pytest.fixture(scope="session")
def torque_body7(fmu_dir) -> Path:
    return build_fmu(FmuSpec("body_chain", 7, "torque"), fmu_dir)


_WITHOUT_SIMUUN = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('fmus', 'orchestrator', 'simuun'):
            raise ImportError('simuun is not installed here')
sys.meta_path.insert(0, Block())
try:
    import fmus
    raise SystemExit('simuun was importable')
except ImportError:
    pass
"""


# a pythonfmu FMU's script (for build_script_fmu): one output, ``t``, the time each step
# reaches; ``{name}`` is its class, so that FMUs of one process can differ by name alone
CLOCK_SCRIPT = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Real

class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t = 0.0
        self.register_variable(Real("t", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.t = t + h
        return True
"""


def built_with_and_without_kernel(spec: FmuSpec, fmu_dir: Path, folder: Path, monkeypatch) -> tuple[Path, Path]:
    """The FMU of ``spec`` as built here, carrying its compiled kernels, and as built into
    ``folder`` where no C compiler is found, carrying none."""
    compiled = build_fmu(spec, fmu_dir)
    monkeypatch.setattr("simuun.build.c_compiler", lambda: None)
    monkeypatch.setattr("simuun.build._said_no_compiler", False)  # as in a process of its own
    plain = build_fmu(spec, folder)
    kernels = {
        fmu: [n for n in zipfile.ZipFile(fmu).namelist() if n.endswith("_kernel.so")] for fmu in (compiled, plain)
    }
    assert kernels[compiled] and not kernels[plain]
    return compiled, plain


def run_without_simuun(code: str, cwd: Path) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter that cannot import simuun's packages."""
    proc = subprocess.run(
        [sys.executable, "-c", _WITHOUT_SIMUUN + textwrap.dedent(code)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    return proc


def wait_until_it_runs(proc: subprocess.Popen, tmp: Path, then: float = 1.0) -> None:
    """Wait until the ``simuun`` process ``proc``, its ``TMPDIR`` being ``tmp``, unpacks its
    FMUs (it runs), then ``then`` seconds more, in which it steps."""
    started = time.monotonic()
    while not any(tmp.rglob("simuun_run_*")):
        assert proc.poll() is None and time.monotonic() - started < 60, proc.communicate()
        time.sleep(0.05)
    time.sleep(then)


def fmu_instance(path, unzip, name: str, reals: dict[str, float] | None = None):
    """An initialised fmpy instance of the FMU at ``path`` (extracted into ``unzip``), with
    the Real start values ``reals`` set first; returns it and the value references by name."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path), str(unzip)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate()
    if reals:
        fmu.setReal([vr[k] for k in reals], list(reals.values()))
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, vr


def build_c_fmu(source: Path, identifier: str, dest: Path) -> Path:
    """Compile the C stand-in in the folder ``source`` (``FOREIGN / "c" / name``) into
    ``dest/<identifier>.fmu``.

    The FMU carries its sources too (``sources/``), as source FMUs from other tools do.
    """
    unzip = dest / identifier
    sources = unzip / "sources"
    sources.mkdir(parents=True)
    shutil.copy(source / "modelDescription.xml", unzip)
    for path in [source.parent / "fmi2_slave.h", *sorted(source.glob("*.c"))]:
        shutil.copy(path, sources)
    if shutil.which("cmake"):
        from fmpy.build import build_platform_binary

        build_dir = dest / f"{identifier}_build"
        build_dir.mkdir()
        build_platform_binary(unzip, build_dir, all_warnings=True)
    else:  # the same compilation by hand: one shared library in binaries/<platform>
        binaries = unzip / "binaries" / fmpy.platform
        binaries.mkdir(parents=True)
        headers = Path(fmpy.__file__).parent / "c-code"
        library = binaries / f"{identifier}{fmpy.sharedLibraryExtension}"
        subprocess.run(
            [
                "gcc",
                "-shared",
                "-fPIC",
                "-O2",
                "-Wall",
                "-Wextra",
                f"-I{headers}",
                f"-I{sources}",
                *map(str, sorted(sources.glob("*.c"))),
                "-o",
                str(library),
            ],
            check=True,
        )
    fmu = dest / f"{identifier}.fmu"
    create_zip_archive(fmu, unzip)
    return fmu


def libpython() -> Path:
    """The shared libpython of this interpreter, as a new user finds it (sysconfig)."""
    name, libdir = sysconfig.get_config_var("LDLIBRARY"), sysconfig.get_config_var("LIBDIR")
    path = Path(libdir or "") / (name or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not path.is_file():
        pytest.fail(
            f"this Python ({sys.executable}) has no shared libpython ({path}); pythonfmu's "
            "FMUs need one in a non-Python host: use a Python built with --enable-shared"
        )
    return path


def host_env(preload: bool = True, tunables: str | None = None) -> dict[str, str]:
    """The environment a non-Python host runs our FMUs in: libpython preloaded, and the
    site-packages holding numpy and scipy on the embedded interpreter's path."""
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONHOME", "PYTHONPATH", "LD_PRELOAD", "GLIBC_TUNABLES", "PYTHONEXECUTABLE")
    }
    paths = dict.fromkeys([sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]])
    env["PYTHONPATH"] = os.pathsep.join(paths)  # numpy, scipy; not simuun: FMUs carry their code
    if preload:
        env["LD_PRELOAD"] = str(libpython())
    if tunables:
        env["GLIBC_TUNABLES"] = tunables
    return env

"""Hostile systems, concurrent runs and odd values, as a user meets them on the command line.

Every test builds its hostile input itself and runs ``simuun`` in a sandbox: a working
folder, a private temporary folder (``TMPDIR``; in-process, ``tempfile.tempdir``) and a
bait folder beside them. The sandbox checks after each test that no ``simuun_*``
temporary folder is left and that the bait folder is exactly as it was: nothing was
written outside the working and temporary folders. Refusals are one line naming the file
and the fault, with a non-zero exit and no traceback. Runs that might hang run in a
subprocess with a timeout, the others in-process under an alarm that fails them after a
deadline.

The sections follow the items of issue 13: 1 component names, 2 unpacking FMUs, 3
file-valued parameters, 4 concurrency, 5 outputs that are inputs, 6 numbers and damaged
files, 7 signals and leftovers, 8 verdicts.
"""

from __future__ import annotations

import io
import json
import os
import pty
import resource
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import CLOCK_SCRIPT, FOREIGN, build_c_fmu, wait_until_it_runs
from fmpy.util import read_csv

from orchestrator.archive import verify_archive
from orchestrator.interrupt import GRACE
from orchestrator.model import Model
from orchestrator.ssp import write_ssd, write_ssp
from orchestrator.system import System
from simuun.build import FmuSpec, build_fmu, build_script_fmu
from simuun.cli import main
from simuun.metrics import undulation_metrics
from simuun.swimmers import Swimmer

SSD = "SystemStructure.ssd"


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else b"" for p in sorted(folder.rglob("*"))}


@dataclass
class Sandbox:
    work: Path
    tmp: Path
    bait: Path
    capsys: pytest.CaptureFixture

    @property
    def env(self) -> dict[str, str]:
        return {**os.environ, "TMPDIR": str(self.tmp)}

    def start(self, *args: str, **options) -> subprocess.Popen:
        """``simuun ARGS`` in a subprocess, in the working folder."""
        return subprocess.Popen(
            [sys.executable, "-m", "simuun.cli", *args],
            cwd=self.work,
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            **options,
        )

    def cli(self, *args: str, timeout: float = 120, **options) -> subprocess.CompletedProcess:
        proc = self.start(*args, **options)
        out, err = proc.communicate(timeout=timeout)  # a hang fails here
        return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)

    def main(self, *args: str, seconds: float = 60) -> subprocess.CompletedProcess:
        """``simuun ARGS`` in this process (cheaper), failed by an alarm after ``seconds``."""
        self.capsys.readouterr()
        with deadline(seconds):
            code = main(list(args))
        out, err = self.capsys.readouterr()
        return subprocess.CompletedProcess(args, code, out, err)

    def temporaries(self) -> list[str]:
        return sorted(p.name for p in self.tmp.iterdir() if p.name.startswith("simuun_"))


@contextmanager
def deadline(seconds: float):
    def expire(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def sandbox(tmp_path, monkeypatch, capsys):
    box = Sandbox(tmp_path / "work", tmp_path / "tmp", tmp_path / "bait", capsys)
    for folder in (box.work, box.tmp, box.bait):
        folder.mkdir()
    (box.bait / "keep.txt").write_text("untouched\n")
    before = snapshot(box.bait)
    monkeypatch.chdir(box.work)
    monkeypatch.setattr(tempfile, "tempdir", str(box.tmp))
    yield box
    assert box.temporaries() == [], "temporary folders left behind"
    assert snapshot(box.bait) == before, "something was written outside the working and temporary folders"


def refused(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    """The one line of a refusal, after checking it is one, with a non-zero exit."""
    assert proc.returncode not in (0, None), proc.stdout
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def swim_ssp(fmu_dir, tmp_path_factory) -> Path:
    """The default swimmer, its drag model beside the body, as an .ssp, 2 s at 0.01 s."""
    return write_ssp(
        Swimmer(coupling="separate").system(fmu_dir),
        tmp_path_factory.mktemp("ssp") / "swim.ssp",
        {"stop_time": 2.0, "step": 0.01, "extrapolation": "linear"},
    )


def rewritten(ssp: Path, dest: Path, ssd=lambda text: text, fmus: dict | None = None) -> Path:
    """A copy of ``ssp`` with its SSD text passed through ``ssd`` and the bytes of its FMU
    ``resources/<name>.fmu`` through ``fmus[name]``."""
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(dest, "w") as out:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == SSD:
                data = ssd(data.decode()).encode()
            elif fmus and Path(item.filename).stem in fmus:
                data = fmus[Path(item.filename).stem](data)
            out.writestr(item, data)
    return dest


def with_members(members: dict[str, bytes], damage=lambda data: data):
    """An FMU transform: add ``members`` (deflated; stored when named ``*.stored``, so that
    their bytes stay as they are), then pass the FMU's bytes through ``damage``."""

    def transform(fmu: bytes) -> bytes:
        buffer = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(fmu)) as src, zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as out:
            for item in src.infolist():
                out.writestr(item, src.read(item.filename))
            for name, data in members.items():
                out.writestr(name, data, compress_type=zipfile.ZIP_STORED if name.endswith(".stored") else None)
        return damage(buffer.getvalue())

    return transform


def bad_crc(data: bytes) -> bytes:
    """The stored member ``b"A" * 64`` made ``b"B" * 64``: its CRC no longer matches."""
    return data.replace(b"A" * 64, b"B" * 64)


# =====================================================================================
# 1. Component names are names, never paths
# =====================================================================================


def test_1_a_component_named_by_an_absolute_path_is_refused_and_nothing_lands_there(sandbox, swim_ssp, fmu_dir):
    target = sandbox.bait / "target"
    rewritten(swim_ssp, sandbox.work / "evil.ssp", ssd=lambda text: text.replace('"gait"', f'"{target}"'))
    refused(sandbox.cli("run", "evil.ssp"), "evil.ssp", f"component name '{target}' is not valid", "path separator")
    # a loose .ssd beside its FMUs, with a name that climbs out of the unpack folder
    system = Swimmer(coupling="separate").system(fmu_dir)  # three components
    write_ssd(system, sandbox.work / "evil.ssd")
    ssd = sandbox.work / "evil.ssd"
    ssd.write_text(ssd.read_text().replace('"drag"', '"../../drag"'))
    refused(sandbox.main("run", "evil.ssd"), "evil.ssd", "component name '../../drag' is not valid")
    assert not target.exists() and not (sandbox.tmp.parent / "drag").exists()


# =====================================================================================
# 2. Every FMU, nested or not, goes through the bounded, path-checked unpacker
# =====================================================================================


def test_2_a_zip_bomb_fmu_inside_an_ssp_is_refused_before_it_is_unpacked(sandbox, swim_ssp):
    rewritten(
        swim_ssp, sandbox.work / "bomb.ssp", fmus={"gait": with_members({"resources/zeros.bin": bytes(50 * 2**20)})}
    )
    assert (sandbox.work / "bomb.ssp").stat().st_size < 4 * 2**20
    refused(
        sandbox.cli("run", "bomb.ssp"),
        "bomb.ssp: component 'gait': gait.fmu: member 'resources/zeros.bin' inflates more than 100-fold",
    )


def test_2_an_fmu_member_with_an_absolute_path_is_refused(sandbox, swim_ssp):
    target = sandbox.bait / "planted.txt"
    rewritten(swim_ssp, sandbox.work / "absolute.ssp", fmus={"drag": with_members({str(target): b"gotcha"})})
    refused(
        sandbox.main("run", "absolute.ssp"),
        f"absolute.ssp: component 'drag': drag.fmu: member '{target}' has an absolute path",
    )


def test_2_an_fmu_whose_header_hides_a_bomb_is_stopped_while_unpacking(sandbox, swim_ssp):
    def understate(data: bytes) -> bytes:  # claim 1000 bytes in the FMU's local and central headers
        data = bytearray(data)
        name = b"resources/zeros.bin"
        local, central = data.index(name) - 30, data.rindex(name) - 46
        struct.pack_into("<I", data, local + 22, 1000)
        struct.pack_into("<I", data, central + 24, 1000)
        return bytes(data)

    rewritten(
        swim_ssp,
        sandbox.work / "liar.ssp",
        fmus={"body": with_members({"resources/zeros.bin": bytes(20 * 2**20)}, understate)},
    )
    refused(sandbox.main("run", "liar.ssp"), "component 'body': body.fmu: member 'resources/zeros.bin' is corrupt")


# =====================================================================================
# 3. File-valued parameters: regular files only, bounded, never echoed, never blocking
# =====================================================================================


@pytest.fixture(scope="module")
def parameter_ssps(fmu_dir, tmp_path_factory) -> dict[str, Path]:
    """A sensors FMU and a CPG FMU, each alone in a system (0.1 s)."""
    folder = tmp_path_factory.mktemp("parameters")
    systems = {}
    for kind, spec in (("sensors", FmuSpec("sensors", 7, sensors=(1, 1))), ("cpg", FmuSpec("cpg", 7))):
        s = System(kind)
        s.add_component(kind, build_fmu(spec, fmu_dir))
        systems[kind] = write_ssp(s, folder / f"{kind}.ssp", {"stop_time": 0.1, "step": 0.01})
    return systems


def test_3_a_fifo_as_wall_layout_and_stdin_as_cpg_config_are_refused_without_hanging(sandbox, parameter_ssps):
    fifo = sandbox.work / "walls.fifo"
    os.mkfifo(fifo)  # nobody ever writes to it
    refused(
        sandbox.cli("run", str(parameter_ssps["sensors"]), "--set", f"sensors.walls={fifo}", timeout=60),
        f"walls '{fifo}': not a regular file",
    )
    proc = sandbox.cli(
        "run", str(parameter_ssps["cpg"]), "--set", "cpg.config=/dev/stdin", stdin=subprocess.PIPE, timeout=60
    )  # a pipe nobody writes to
    refused(proc, "cpg config '/dev/stdin': not a regular file")


def test_3_a_device_a_huge_file_and_a_system_file_as_parameters_are_refused(sandbox, parameter_ssps):
    huge = sandbox.work / "huge.json"
    with open(huge, "wb") as file:
        file.truncate(2**30)  # a sparse gigabyte
    secret = sandbox.work / "passwd"
    secret.write_text("root:x:0:0:SECRET-LINE:/root:/bin/bash\n")
    cases = [
        ("cpg", "cpg.config=/dev/zero", "cpg config '/dev/zero': not a regular file"),
        ("cpg", f"cpg.config={huge}", f"cpg config '{huge}': file too large (1073741824 bytes, at most "),
        ("sensors", f"sensors.walls={secret}", f"walls '{secret}': line 1: expected 2 numbers 'x y', got 1 field"),
    ]
    for system, assignment, fault in cases:
        line = refused(sandbox.main("run", str(parameter_ssps[system]), "--set", assignment), fault)
        assert "SECRET" not in line


# =====================================================================================
# 4. Concurrency: unique temporary names beside every target, renamed into place
# =====================================================================================


def test_4_four_runs_and_four_builds_at_once_on_one_empty_cache_and_one_out(sandbox):
    """Each round starts on an empty FMU cache; all four swimmers write the same CSV (and
    plot). Every process exits 0, each swimmer's U is its own, and the CSV left is one
    whole run's: its amplitude picks the run, and the U it gives is that run's exactly."""
    amplitudes = (20.0, 25.0, 30.0, 35.0)
    csv = sandbox.work / "shared.csv"
    for round_ in range(2):
        cache = sandbox.work / f"cache{round_}"
        swims = [
            sandbox.start(
                "swim", "--stop-time", "2", "--amplitude", str(a), "--out", csv.name, "--json", "--fmu-dir", str(cache)
            )
            for a in amplitudes
        ]
        builds = [
            sandbox.start(
                "build", "--kinds", "body_chain", "drag_model", "gait", "--actuation", "prescribed", "--out", str(cache)
            )
            for _ in range(4)
        ]
        answers = [proc.communicate(timeout=300) for proc in swims + builds]
        for proc, (_, err) in zip(swims + builds, answers):
            assert proc.returncode == 0, err
        U = {a: json.loads(out)["U"] for a, (out, _) in zip(amplitudes, answers)}
        assert len(set(U.values())) == 4
        result = read_csv(csv)
        # eq. 3 at f = 1 Hz: A = |phi + i phi' / (2 pi)| at every row (the rows are too few for the peak)
        joint = result["body.joint[1].angle"], result["body.joint[1].rate"] / (2 * np.pi)
        amplitude = float(np.degrees(np.hypot(*joint)).mean())
        mine = min(amplitudes, key=lambda a: abs(a - amplitude))
        assert abs(mine - amplitude) < 0.5
        steps = replace(Swimmer(amplitude=np.radians(mine)).settings(), stop_time=2.0).steps  # its own step
        assert len(result) == steps + 1 and np.all(np.diff(result["time"]) > 0)
        middle = (result["body.link[4].x"], result["body.link[4].y"])
        angles = np.column_stack([result[f"body.joint[{i}].angle"] for i in range(1, 7)])
        m = undulation_metrics(result["time"], np.column_stack(middle), result["body.link[4].theta"], angles, [0.1] * 7)
        assert m.U == pytest.approx(U[mine], rel=1e-12)
        assert (sandbox.work / "shared.png").read_bytes()[:4] == b"\x89PNG"
        fmus = sorted(cache.glob("*.fmu"))  # beside them only the builders' lock files
        assert [p.name for p in fmus] == ["BodyChain7Prescribed.fmu", "DragModel7.fmu", "Gait7.fmu"]
        assert sorted(p.name for p in cache.iterdir() if p not in fmus) == [f".{p.name}.lock" for p in fmus]
        for fmu in fmus:
            verify_archive(fmu)  # whole, undamaged
            Model.load(fmu)
        assert not [p for p in sandbox.work.rglob("*") if ".part" in p.name]


# =====================================================================================
# 5. No output may be one of the inputs, nor two outputs one file
# =====================================================================================


def test_5_an_output_that_is_an_input_or_another_output_is_refused_before_anything_is_written(
    sandbox, swim_ssp, fmu_dir
):
    system = sandbox.work / "a.ssp"
    system.write_bytes(swim_ssp.read_bytes())
    (sandbox.work / "link.csv").symlink_to(system)
    config = sandbox.work / "cpg.json"
    config.write_text("{}")
    fmus = ["--fmu-dir", str(fmu_dir)]
    cases = [
        (("run", "a.ssp", "--out", "a.ssp"), "--out 'a.ssp' is the system 'a.ssp'"),
        (("run", "a.ssp", "--out", "link.csv"), "--out 'link.csv' is the system 'a.ssp'"),
        (("graph", "a.ssp", "--out", "a.ssp"), "--out 'a.ssp' is the system 'a.ssp'"),
        (("swim", "--ssp", "x.ssp", "--out", "x.ssp", *fmus), "--ssp 'x.ssp' and --out 'x.ssp' are the same file"),
        (("swim", "--out", "x.png", *fmus), "--plot 'x.png' and --out 'x.png' are the same file"),
        (("swim", "--out", "x.csv", "--animation", "./x.csv", *fmus), "--animation 'x.csv' and --out 'x.csv'"),
        (
            ("swim", "--control", "cpg", "--cpg-config", "cpg.json", "--out", "cpg.json", *fmus),
            "--out 'cpg.json' is --cpg-config",
        ),
        (("swim", "--out", str(fmu_dir / "Gait7.fmu"), *fmus), "is the FMU of component 'gait'"),
    ]
    for args, fault in cases:
        refused(sandbox.main(*args), fault)
    assert system.read_bytes() == swim_ssp.read_bytes() and config.read_text() == "{}"
    assert sorted(p.name for p in sandbox.work.iterdir()) == ["a.ssp", "cpg.json", "link.csv"]


# =====================================================================================
# 6. Numbers range-checked before allocation; damaged and illegal FMUs
# =====================================================================================


def test_6_stored_settings_out_of_range_name_the_file(sandbox, swim_ssp):
    for name, old, new, fault in (
        ("inf.ssp", 'stop_time="2.0"', 'stop_time="INF"', "stop_time must be a finite number"),
        ("tiny.ssp", 'step="0.01"', 'step="1e-300"', "step 1e-300 is below the resolution"),
    ):
        rewritten(swim_ssp, sandbox.work / name, ssd=lambda text: text.replace(old, new))  # noqa: B023 - called here
        refused(sandbox.main("run", name), f"{name}: {fault}")
    # from the command line: refused before 80 GB are asked for, and fixed by a larger step
    refused(sandbox.main("run", str(swim_ssp), "--stop-time", "1e6"), "more than the limit of 2.15 GB")
    assert sandbox.main("run", "tiny.ssp", "--step", "0.01", "--json").returncode == 0


def test_6_a_damaged_fmu_in_the_cache_is_rebuilt_and_one_in_an_ssp_is_refused(sandbox, swim_ssp, fmu_dir):
    cache = sandbox.work / "cache"
    cache.mkdir()
    for fmu in fmu_dir.glob("*7*.fmu"):
        (cache / fmu.name).write_bytes(fmu.read_bytes())
    gait = cache / "Gait7.fmu"
    gait.write_bytes(with_members({"resources/data.stored": b"A" * 64}, bad_crc)(gait.read_bytes()))
    assert sandbox.main("swim", "--stop-time", "2", "--out", "s.csv", "--fmu-dir", str(cache)).returncode == 0
    verify_archive(gait)  # rebuilt whole

    rewritten(
        swim_ssp, sandbox.work / "crc.ssp", fmus={"gait": with_members({"resources/data.stored": b"A" * 64}, bad_crc)}
    )
    refused(sandbox.main("run", "crc.ssp"), "component 'gait': gait.fmu: member 'resources/data.stored' is corrupt")
    rewritten(
        swim_ssp, sandbox.work / "escape.ssp", fmus={"gait": with_members({"resources/../../../escape.txt": b"x"})}
    )
    refused(
        sandbox.main("run", "escape.ssp"),
        "escape.ssp: component 'gait': gait.fmu: member 'resources/../../../escape.txt' escapes the extraction folder",
    )


RAMP = CLOCK_SCRIPT  # one output, the time each step reaches

# a fresh process that runs an FMU from the cache, then builds one
RUN_THEN_BUILD = f"""
import sys, zipfile
from orchestrator import MasterSettings, simulate
from orchestrator.system import System
from simuun.build import build_script_fmu

system = System("ramp")
system.add_component("ramp", sys.argv[1])
simulate(system, MasterSettings(stop_time=0.1, step=0.05))
later = build_script_fmu({RAMP!r}.format(name="Ramp2"), sys.argv[2])
print("\\n".join(n for n in zipfile.ZipFile(later).namelist() if n.startswith("binaries/")))
"""


def test_6_an_fmu_built_after_a_run_in_the_same_process_has_its_binaries(sandbox):
    """A run leaves each pythonfmu FMU's resources on ``sys.path``, and they hold a copy of
    pythonfmu without its binaries: a builder first imported from there would build FMUs
    that cannot load (and put them in the shared cache)."""
    cached = build_script_fmu(RAMP.format(name="Ramp1"), sandbox.work / "cache")
    proc = subprocess.run(
        [sys.executable, "-c", RUN_THEN_BUILD, str(cached), str(sandbox.work / "built")],
        env=sandbox.env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert any(name.startswith(f"binaries/{fmpy.platform}/") for name in proc.stdout.split()), proc.stdout


# =====================================================================================
# 7. Signals: results kept, temporary folders gone, the shell's exit codes; no leftovers
# =====================================================================================

SLOW = """
import time
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

class Slow(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y, self.hang_at = 0.0, 1e9
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Real("hang_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))

    def do_step(self, t, h):
        time.sleep(0.002)
        while t >= self.hang_at:  # a hung step: never returns by itself
            time.sleep(0.05)
        self.y = t + h
        return True
"""


@pytest.fixture(scope="module")
def slow_ssps(tmp_path_factory) -> dict[str, Path]:
    """A pythonfmu FMU that sleeps 2 ms a step (and hangs from ``hang_at``) and a C FMU
    that hangs at 0.2 s, each alone in a system of 1000 s at 0.01 s."""
    folder = tmp_path_factory.mktemp("slow")
    fmus = {
        "python": build_script_fmu(SLOW, folder / "python"),
        "native": build_c_fmu(FOREIGN / "c" / "stuck", "Stuck", folder),
    }
    systems = {}
    for kind, fmu in fmus.items():
        s = System(kind)
        s.add_component("c", fmu)
        systems[kind] = write_ssp(s, folder / f"{kind}.ssp", {"stop_time": 1000.0, "step": 0.01})
    return systems


def interrupted(sandbox: Sandbox, ssp: Path, signum: int, *args: str) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``ssp`` into ``out.csv``; once it steps, send ``signum``; the process and the
    seconds from the signal to its end."""
    proc = sandbox.start("run", str(ssp), "--out", "out.csv", *args)
    wait_until_it_runs(proc, sandbox.tmp)
    proc.send_signal(signum)
    sent = time.monotonic()
    out, err = proc.communicate(timeout=60)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), time.monotonic() - sent


def kept_rows(sandbox: Sandbox, until: float | None = None) -> np.ndarray:
    rows = read_csv(sandbox.work / "out.csv")
    assert len(rows) > 10 and rows["time"][0] == 0 and np.all(np.diff(rows["time"]) > 0)
    np.testing.assert_allclose(rows["c.y"], rows["time"], atol=1e-12)
    if until is not None:
        assert rows["time"][-1] == pytest.approx(until)
    return rows


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_7_sigterm_and_sighup_keep_the_results_and_exit_with_the_shells_codes(sandbox, slow_ssps, signum, code):
    proc, seconds = interrupted(sandbox, slow_ssps["python"], signum)
    assert proc.returncode == code and seconds < 10
    refused(proc, f"interrupted by {signal.Signals(signum).name}", "results up to then written to out.csv")
    kept_rows(sandbox)


def test_7_the_first_ctrl_c_stops_a_python_fmu_hung_in_its_step(sandbox, slow_ssps):
    proc, seconds = interrupted(sandbox, slow_ssps["python"], signal.SIGINT, "--set", "c.hang_at=0.3")
    assert proc.returncode == 130 and GRACE <= seconds < GRACE + 5
    refused(proc, "interrupted by SIGINT", "results up to then written to out.csv")
    kept_rows(sandbox, until=0.3)


def test_7_a_native_fmu_hung_in_its_step_is_abandoned_with_the_results_written(sandbox, slow_ssps):
    proc, seconds = interrupted(sandbox, slow_ssps["native"], signal.SIGINT)
    assert proc.returncode == 130 and 2 * GRACE <= seconds < 2 * GRACE + 5
    refused(
        proc,
        "interrupted by SIGINT; a component did not return from its call within 4 s",
        "results up to then written to out.csv",
    )
    rows = read_csv(sandbox.work / "out.csv")
    np.testing.assert_allclose(rows["time"], np.arange(21) * 0.01, atol=1e-12)


def test_7_a_full_disk_names_the_file_and_leaves_no_partial_file(sandbox, swim_ssp):
    def small_files():  # a file may grow to 1 MiB only (an FMU is 0.7 MB): the 2 MB CSV cannot be written
        resource.setrlimit(resource.RLIMIT_FSIZE, (2**20, 2**20))

    proc = sandbox.cli("run", str(swim_ssp), "--stop-time", "10", "--out", "big.csv", preexec_fn=small_files)
    refused(proc, "big.csv: cannot be written (File too large)")
    assert sorted(p.name for p in sandbox.work.iterdir()) == []


def test_7_a_long_build_shows_progress_and_stops_on_the_first_ctrl_c(sandbox):
    leader, follower = pty.openpty()  # progress is for terminals
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "simuun.cli",
            "build",
            "--links",
            "30",
            "--kinds",
            "body_chain",
            "drag_model",
            "gait",
            "--actuation",
            "prescribed",
            "--out",
            "built",
        ],
        cwd=sandbox.work,
        env=sandbox.env,
        stdout=subprocess.PIPE,
        stderr=follower,
        timeout=120,
    )
    os.close(follower)
    shown = os.read(leader, 4096).decode()
    os.close(leader)
    assert proc.returncode == 0
    assert [line for line in shown.splitlines() if line.strip()] == [
        "building BodyChain30Prescribed.fmu",
        "building DragModel30.fmu",
        "building Gait30.fmu",
    ]

    build = sandbox.start("build", "--links", "500", "--out", "fmus500")
    started = time.monotonic()
    while not any(p.startswith("simuun_build_") for p in sandbox.temporaries()):
        assert build.poll() is None and time.monotonic() - started < 60
        time.sleep(0.05)
    build.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out, err = build.communicate(timeout=60)
    assert build.returncode == 130 and time.monotonic() - sent < 5
    assert err.strip() == "simuun: interrupted by SIGINT"
    assert not [p for p in sandbox.work.rglob("*") if ".part" in p.name]


# =====================================================================================
# 8. Verdicts: no fake figures, notes instead of failures, errors for what matches nothing
# =====================================================================================


def test_8_a_body_that_does_not_undulate_gets_no_figures_but_a_note(sandbox, fmu_dir):
    proc = sandbox.main("swim", "--frequency", "0", "--stop-time", "2", "--json", "--fmu-dir", str(fmu_dir))
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert "U" not in report and "frequency" not in report and "does not undulate" in report["note"]
    assert len(read_csv(sandbox.work / "swim.csv")) == 201


@pytest.mark.parametrize(
    "stop_time, needs",
    [
        ("1.5", "at least 2 s (this one is 1.5 s)"),  # 9 steps of 1/6 s
        ("1.8", "at least 2 s (this one is 1.8 s)"),
    ],
)
def test_8_a_run_too_short_for_U_keeps_its_results_with_a_note_and_exits_0(
    sandbox, fmu_dir, swim_ssp, stop_time, needs
):
    proc = sandbox.main("swim", "--stop-time", stop_time, "--fmu-dir", str(fmu_dir))
    assert proc.returncode == 0 and proc.stderr == ""
    assert proc.stdout.splitlines()[-1] == (
        "note: the run is too short for U, which averages whole wave periods "
        "over the last half of the run: it needs two wave periods, at the 1 Hz "
        f"of the joints {needs}"
    )
    assert "U     =" not in proc.stdout
    assert read_csv(sandbox.work / "swim.csv")["time"][-1] == pytest.approx(float(stop_time))
    assert (sandbox.work / "swim.png").exists()
    proc = sandbox.main("run", str(swim_ssp), "--stop-time", stop_time, "--out", "run.csv")
    assert proc.returncode == 0 and proc.stdout.splitlines()[-1].endswith(needs)


def test_8_a_predict_pattern_that_matches_nothing_is_refused(sandbox, swim_ssp):
    refused(
        sandbox.main("run", str(swim_ssp), "--predict", "nosuch.*"),
        "predict pattern 'nosuch.*' matches no connected input",
    )


def test_8_adaptive_steps_give_the_wavelength_and_keep_to_min_step(sandbox, fmu_dir):
    """On this grid (steps of 1 to 8 ms) the samples' plain mean gave a wavelength of 0.682 m.
    The step control acts on the predicted drag forces: the body carrying its drag has none."""
    adaptive = (
        "swim",
        "--adaptive",
        "--tolerance",
        "3e-3",
        "--min-step",
        "0.001",
        "--stop-time",
        "3",
        "--json",
        "--out",
        "a.csv",
        "--fmu-dir",
        str(fmu_dir),
    )
    refused(sandbox.main(*adaptive), "adaptive steps", "there are none to predict: use coupling 'separate'")
    proc = sandbox.main(*adaptive, "--coupling", "separate")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["wavelength"] == pytest.approx(0.7, rel=1e-6)  # N = 7 links of 0.1 m, one wave on the body
    steps = read_csv(sandbox.work / "a.csv")["master.step_size"][1:]
    assert steps.min() >= 0.001 * (1 - 1e-9) and steps.max() > 4 * steps.min()  # it adapted

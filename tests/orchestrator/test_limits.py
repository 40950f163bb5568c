"""What the engine refuses before it runs, and the bounds it keeps while running.

Component names are names, never paths; every FMU is an untrusted archive, checked when
it is added and unpacked through the bounded unpacker into a numbered folder, all the
FMUs of a run within one budget; master settings are range-checked and the results'
size bounded before anything is allocated; predict patterns must match.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import CLOCK_SCRIPT

import orchestrator.master as master
import orchestrator.results as results
from orchestrator.errors import ArchiveError, SimulationError, SystemDescriptionError
from orchestrator.master import simulate
from orchestrator.model import Model
from orchestrator.settings import MasterSettings
from orchestrator.system import System
from simuun.build import build_script_fmu
from simuun.swimmers import Swimmer

CLOCK = CLOCK_SCRIPT.format(name="Clock")


@pytest.fixture(scope="module")
def clock(tmp_path_factory) -> Path:
    return build_script_fmu(
        CLOCK, tmp_path_factory.mktemp("clock"), canGetAndSetFMUstate=True, canHandleVariableCommunicationStepSize=True
    )


def rebuilt(fmu: Path, dest: Path, extra: dict[str, bytes], compression=zipfile.ZIP_DEFLATED) -> Path:
    """A copy of ``fmu`` with the members ``extra`` added."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as out:
        for item in src.infolist():
            out.writestr(item, src.read(item.filename))
        for name, data in extra.items():
            out.writestr(name, data, compress_type=compression)
    return dest


# -- component names ------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, fault",
    [
        ("", "is empty"),
        ("   ", "is empty"),
        ("/tmp/target", "contains a path separator"),
        ("../up", "contains '.'"),
        ("a\\b", "contains a path separator"),
        ("line\nbreak", "contains a control character"),
        ("esc\x1b[31m", "contains a control character"),
        ("evil\u202egnp", "contains a control character"),  # a right-to-left override
        ("x" * 256, "is longer than 255 characters"),
    ],
)
def test_a_component_name_is_refused_unless_it_is_a_name(clock, name, fault):
    model = Model.load(clock)
    with pytest.raises(SystemDescriptionError) as info:
        System().add_component(name, model)
    message = str(info.value)
    assert message.startswith("component name ") and f"is not valid: it {fault}" in message
    assert "\n" not in message and "\x1b" not in message and "\u202e" not in message


def test_names_other_tools_write_are_kept_and_run(clock):
    s = System()
    names = ("Drive Train", "motor_1", "Ü-Bahn", "a[1]", "~", "$HOME")
    for name in names:
        s.add_component(name, clock)
    r = simulate(s, MasterSettings(stop_time=0.05, step=0.01))
    for name in names:
        np.testing.assert_allclose(r[f"{name}.t"], r["time"], atol=1e-12)


# -- FMUs as untrusted archives ----------------------------------------------------------


def test_an_fmu_is_checked_as_an_archive_when_it_is_added(clock, tmp_path):
    outside = tmp_path / "outside.txt"
    cases = {
        "bomb.fmu": (
            {"resources/zeros.bin": bytes(5 * 2**20)},
            "bomb.fmu: member 'resources/zeros.bin' inflates more than 100-fold (a zip bomb?)",
        ),
        "absolute.fmu": ({str(outside): b"x"}, f"absolute.fmu: member '{outside}' has an absolute path"),
        "dotdot.fmu": (
            {"resources/../../x": b"x"},
            "dotdot.fmu: member 'resources/../../x' escapes the extraction folder",
        ),
    }
    for name, (extra, message) in cases.items():
        fmu = rebuilt(clock, tmp_path / name, extra)
        with pytest.raises(ArchiveError) as info:
            System().add_component("c", fmu)
        assert str(info.value) == message
    assert not outside.exists()


def test_a_model_description_with_entities_is_refused(clock, tmp_path):
    with zipfile.ZipFile(clock) as zf:
        xml = zf.read("modelDescription.xml").decode()
    bomb = xml.replace("<fmiModelDescription", '<!DOCTYPE x [<!ENTITY a "aaaa">]>\n<fmiModelDescription', 1)
    fmu = tmp_path / "entities.fmu"
    with zipfile.ZipFile(clock) as src, zipfile.ZipFile(fmu, "w") as out:
        for item in src.infolist():
            data = bomb.encode() if item.filename == "modelDescription.xml" else src.read(item.filename)
            out.writestr(item, data)
    with pytest.raises(ArchiveError, match=r"^entities\.fmu: modelDescription\.xml: XML with a DOCTYPE"):
        Model.load(fmu)


def test_a_damaged_member_stops_the_run_naming_component_fmu_and_member(clock, tmp_path):
    fmu = rebuilt(clock, tmp_path / "damaged.fmu", {"resources/data.txt": b"A" * 64}, zipfile.ZIP_STORED)
    s = System()
    s.add_component("c", fmu)  # the directory is sound: only reading the data shows the damage
    data = fmu.read_bytes()
    fmu.write_bytes(data.replace(b"A" * 64, b"B" * 64))
    work = tmp_path / "work"
    work.mkdir()
    with pytest.raises(ArchiveError, match=r"^component 'c': damaged\.fmu: member 'resources/data\.txt' is corrupt"):
        simulate(s, MasterSettings(stop_time=0.1, step=0.01), workdir=work)
    assert list(work.iterdir()) == []


def test_the_fmus_of_a_run_share_one_unpacking_budget(clock, monkeypatch):
    with zipfile.ZipFile(clock) as zf:
        size = sum(info.file_size for info in zf.infolist())
    s = System()
    for name in ("a", "b", "c"):  # one FMU, unpacked once per component
        s.add_component(name, clock)
    monkeypatch.setattr(master, "MAX_UNPACKED_BYTES", int(2.5 * size))
    with pytest.raises(ArchiveError, match=r"^component 'c': Clock\.fmu: unpacks to more than the limit of "):
        simulate(s, MasterSettings(stop_time=0.1, step=0.01))
    monkeypatch.setattr(master, "MAX_UNPACKED_BYTES", 3 * size)
    assert len(simulate(s, MasterSettings(stop_time=0.1, step=0.01))) == 11


# -- numbers ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(stop_time="INF"), "stop_time must be a finite number, got inf"),
        (dict(stop_time=float("nan")), "stop_time must be a finite number, got nan"),
        (dict(tolerance="-INF"), "tolerance must be a finite number, got -inf"),
        (dict(max_step="INF"), "max_step must be a finite number, got inf"),
        (dict(step=1e-300), "step 1e-300 is below the resolution of times up to 10 s (at least 1e-11)"),
        (dict(stop_time=1e12), "step 0.01 is below the resolution of times up to 1e+12 s (at least 1)"),
        (
            dict(stop_time=1e8, step=0.01),
            "stop time 1e+08 at step 0.01 takes 1e+10 steps, more than the limit of 1e+09",
        ),
        (dict(adaptive=True, min_step=1e-300), "min_step 1e-300 is below the resolution"),
        (dict(adaptive=True, step=1e-4, min_step=1e-3), "step 0.0001 is shorter than min_step 0.001"),
        (dict(adaptive=True, stop_time=1e-4, min_step=1e-3, step=1e-3), "the run 0.0001 is shorter than min_step"),
        (
            dict(adaptive=True, output_interval=0.02, min_step=0.03, step=0.02),
            "step 0.02 is shorter than min_step 0.03",
        ),
        (
            dict(adaptive=True, output_interval=0.02, min_step=0.03, step=0.04),
            "output_interval 0.02 is shorter than min_step",
        ),
    ],
)
def test_settings_out_of_range_are_refused(options, message):
    with pytest.raises(SystemDescriptionError) as info:
        MasterSettings(**options)
    assert message in str(info.value)


def test_results_that_cannot_fit_are_refused_before_anything_runs(fmu_dir):
    system = Swimmer().system(fmu_dir)
    with pytest.raises(SystemDescriptionError) as info:
        simulate(system, MasterSettings(stop_time=1e6, step=0.01))
    message = str(info.value)
    assert message.startswith("recording 100000002 rows of ") and "more than the limit of 2.15 GB" in message
    assert "output interval" in message


def test_an_adaptive_run_that_outgrows_the_limit_stops_with_its_rows(clock, monkeypatch):
    s = System()
    s.add_component("c", clock)
    monkeypatch.setattr(results, "MAX_RESULT_BYTES", 8 * 3 * 100)  # 100 rows of time, c.t, step size
    with pytest.raises(
        SimulationError, match=r"^the results reached the limit of .* \(100 rows of 3 columns\)"
    ) as info:
        simulate(s, MasterSettings(stop_time=10.0, step=0.01, max_step=0.01, adaptive=True))
    kept = info.value.result
    assert len(kept) == 100
    np.testing.assert_allclose(kept["c.t"], kept["time"], atol=1e-12)


def test_a_predict_pattern_that_matches_no_input_is_refused(fmu_dir):
    system = Swimmer(coupling="separate").system(fmu_dir)  # the drag forces are connected inputs
    with pytest.raises(
        SystemDescriptionError,
        match=r"^predict pattern 'nosuch\.\*' matches no connected input "
        r"\(connected inputs are named like 'body\.joint\[1\]\.angle_ref'\)$",
    ):
        simulate(system, MasterSettings(stop_time=0.1, step=0.01, predict="body.link[*].fx nosuch.*"))

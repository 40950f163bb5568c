"""Exchange with other tools: our .ssp files and FMUs run the same elsewhere.

- fmpy's SSP runner applies no parameter bindings, only the FMUs' own start values: a
  ``.ssp`` written by :meth:`simuun.runs.Run.to_ssp` (``simuun swim --ssp``) or of a
  centering set-up carries its values in its FMU copies, so fmpy runs the same system
  with no parameter set.
- Every kind :func:`simuun.build.build_fmus` (``simuun build``) makes passes fmpy's
  validation and runs alone, under its defaults, in ``fmpy.simulate_fmu`` and in the Rust
  FMI simulator ``fmi-sim`` (built once with cargo into ``~/.cache/simuun``), with the
  same outputs.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import host_env
from fmi_sim import executable as fmi_sim_executable
from fmpy.ssp.simulation import simulate_ssp
from fmpy.util import read_csv
from fmpy.validation import validate_fmu

from orchestrator import MasterSettings, simulate
from orchestrator.ssp import read_system, write_ssp
from simuun import Centering, CpgSwimmer, Swimmer
from simuun.build import build_fmus
from simuun.swimmers import CPG_NEURAL_RTOL

KINDS = (
    "BodyChain4Prescribed",
    "BodyChain4Torque",
    "DragModel4",
    "Environment4",
    "Friction4",
    "Gait4",
    "Cpg4",
    "Sensors4L1x2",
    "Centering2",
)
# start values that make each FMU do something alone (the defaults leave the body at rest)
STARTS = {
    "BodyChain4Prescribed": {"joint[1].angle_ref": 0.3, "joint[2].rate_ref": 0.5, "link[1].fx": 0.05},
    "BodyChain4Torque": {"joint[1].angle0": 0.2, "joint[2].torque": 0.01, "link[4].fy": -0.02},
    "DragModel4": {"link[2].theta": 0.3, "link[2].vx": 0.2, "link[2].vy": -0.1, "link[3].omega": 1.0},
    "Environment4": {"link[2].theta": 0.3, "link[2].vx": 0.2, "link[2].vy": -0.1, "link[3].omega": 1.0},
    "Friction4": {"link[2].theta": 0.3, "link[2].vx": 0.002, "link[3].vy": -0.02, "mu_n": 0.5, "link[3].mass": 2.0},
    "Gait4": {"frequency": 1.5, "offset_in": 0.1},
    "Cpg4": {"tonic_left": 1.3, "joint[2].angle": 0.2},
    "Sensors4L1x2": {"link[1].y": 0.1, "link[1].theta": 0.2},
    "Centering2": {"sensor[1].left": 0.5, "sensor[2].right": 0.4},
}
STOP, STEP = 0.3, 0.01


# =====================================================================================
# .ssp files in fmpy's runner, with no parameter set
# =====================================================================================


def _U(result: np.ndarray, middle: int, frequency: float, lag: float, h: float) -> float:
    """The middle link's mean velocity over the whole periods in the last half, signed as
    SPEC says (> 0: opposite to the wave), computed here from the raw columns."""
    t = result["time"] + h  # fmpy labels each row with the start of the step it ends
    periods = math.floor(0.5 * (t[-1] - t[0]) * frequency + 1e-9)
    t1, t0 = t[-1], t[-1] - periods / frequency
    d = np.array(
        [
            np.interp(t1, t, result[f"body.link[{middle}].{q}"]) - np.interp(t0, t, result[f"body.link[{middle}].{q}"])
            for q in "xy"
        ]
    )
    theta = result[f"body.link[{middle}].theta"][t >= t0]
    towards_head = np.sign(d @ np.array([np.cos(theta).mean(), np.sin(theta).mean()]))
    wave_towards_head = np.sign(lag)  # eq. 3 with + i phi_lag: a positive lag runs to the head
    return float(-towards_head * wave_towards_head * np.hypot(*d) * frequency / periods)


# s: the rough swimmer's runs, ours and fmpy's (4000 of fmpy's 1 ms steps). Its U is steady from
# the first periods: over 4 s it is over 15 s's to 7 digits (-0.22474489 against -0.22474491 m/s)
ROUGH_STOP = 4.0


@pytest.fixture(scope="module")
def rough_swimmer(tmp_path_factory, fmu_dir):
    folder = tmp_path_factory.mktemp("rough")
    run = Swimmer(lambda_t=10.0, lambda_n=1.0, amplitude=math.radians(60)).run(ROUGH_STOP, fmu_dir=fmu_dir)
    return run.to_ssp(folder / "s.ssp"), run.metrics


def test_fmpy_runs_the_rough_swimmer_ssp_as_written_without_a_parameter_set(rough_swimmer):
    ssp, ours = rough_swimmer
    theirs = simulate_ssp(str(ssp), stop_time=ROUGH_STOP, step_size=1e-3)
    U = _U(theirs, 4, 1.0, 2 * math.pi / 7, 1e-3)
    assert ours["U"] < -0.2  # the rough body swims with the wave
    assert abs(U / ours["U"] - 1) < 0.01, (U, ours["U"])
    # the rough body's drag and the 60 degree gait came from the FMU copies' start values
    assert np.max(theirs["gait.joint[1].angle"]) == pytest.approx(math.radians(60), rel=1e-3)


def test_the_bindings_say_what_the_fmu_copies_start_from(rough_swimmer, tmp_path):
    """Read back by our reader: each bound value is the copy's start value too."""
    ssp, _ = rough_swimmer
    system, _ = read_system(ssp, tmp_path / "read")
    assert system.get("body.drag.lambda_t") == 10.0
    for name, component in system.components.items():
        assert component.values
        for variable, value in component.values.items():
            start = component.model.variables[variable].start
            assert type(value)(start if type(value) is not bool else start == "true") == value, (name, variable)


def test_the_centering_ssp_runs_in_fmpy(tmp_path, fmu_dir):
    """The report's CPG set-up in the bundled bends, written without running (``simuun
    centering --walls bends --preset report --ssp FILE --no-run``, docs/fmus.md): the walls
    are inline JSON in the sensors FMU's copy, the CPG's and the controller's values are in
    theirs. fmpy's runner feeds every input one step late, which the CPG's muscles
    survive only at small steps (at 0.01 s the body diverges at t = 0.23 s): 4 s at 0.0025 s,
    against our run of the same file."""
    setup = Centering.report("cpg", walls="bends").prepared(fmu_dir)
    ssp = write_ssp(setup.system(fmu_dir), tmp_path / "centering.ssp", setup.settings())
    theirs = simulate_ssp(str(ssp), stop_time=4.0, step_size=0.0025)
    assert theirs["time"][-1] + 0.0025 >= 4.0 - 1e-9
    system, settings = read_system(ssp, tmp_path / "ours")
    ours = simulate(system, MasterSettings.from_dict(settings, stop_time=4.0))
    t = theirs["time"] + 0.0025  # fmpy labels each row with the start of the step it ends
    for q in ("x", "y"):  # the head swims 1 m along the first straight of bends
        np.testing.assert_allclose(
            np.interp(ours["time"][10:], t, theirs[f"body.link[1].{q}"]),
            ours[f"body.link[1].{q}"][10:],
            atol=0.05,
            err_msg=q,
        )
    assert ours["body.link[1].x"][-1] - ours["body.link[1].x"][0] > 0.9
    # the sensors see the walls of bends, 0.6 m apart, and the controller steers the CPG
    width = theirs["sensors.sensor[2].left"] + theirs["sensors.sensor[2].right"]
    assert np.all(np.abs(width[400:] - 0.6) < 0.1)
    assert np.ptp(theirs["centering.tonic_left"]) > 0.005 and theirs["sensors.touched"].max() == 0.0


def test_a_cpg_swimmer_ssp_with_inputs_bound_but_not_connected_runs_in_fmpy(tmp_path, fmu_dir):
    """The CPG's tonic inputs are set, not wired: the SSD declares them as no connectors
    (fmpy's runner fails on an unconnected input connector), and the FMU copy starts from
    them. Unequal drives turn the swimmer left in fmpy as in ours."""
    run = CpgSwimmer(tonic_left=1.2, tonic_right=0.8).run(3.0, fmu_dir=fmu_dir)
    ssp, csv = run.to_ssp(tmp_path / "cpg.ssp"), run.to_csv(tmp_path / "cpg.csv")
    theirs = simulate_ssp(str(ssp), stop_time=3.0, step_size=0.0025)
    ours = read_csv(csv)
    for q in ("x", "y"):
        assert theirs[f"body.link[1].{q}"][-1] == pytest.approx(ours[f"body.link[1].{q}"][-1], abs=0.05), q
    # the middle link's mean heading over the last half second against the first's
    turned = [
        np.unwrap(r["body.link[4].theta"])[r["time"] > 2.5].mean()
        - np.unwrap(r["body.link[4].theta"])[r["time"] < 0.5].mean()
        for r in (theirs, ours)
    ]
    assert turned[0] > 0.1 and turned[1] > 0.1  # counter-clockwise: to the left
    assert turned[0] == pytest.approx(turned[1], rel=0.2)
    values = read_system(ssp, tmp_path / "read")[0].components["cpg"].values
    assert (values["tonic_left"], values["tonic_right"], values["rtol"]) == (1.2, 0.8, CPG_NEURAL_RTOL)


# =====================================================================================
# every kind alone in fmpy and in fmi-sim
# =====================================================================================


@pytest.fixture(scope="session")
def fmi_sim() -> Path:
    try:
        return fmi_sim_executable()
    except RuntimeError as exc:
        pytest.fail(str(exc))


@pytest.fixture(scope="module")
def kit(tmp_path_factory) -> dict[str, Path]:
    built = {path.stem: path for path in build_fmus(4, tmp_path_factory.mktemp("kit")).values()}
    assert sorted(built) == sorted(KINDS)
    return built


def _fmi_sim(exe: Path, fmu: Path, out: Path, starts: dict[str, float]) -> np.ndarray:
    args = [
        str(exe),
        "--model",
        str(fmu),
        "-o",
        str(out),
        "co-simulation",
        "-f",
        repr(STOP),
        "--output-interval",
        repr(STEP),
    ]
    for name, value in starts.items():
        args += ["--init-values", f"{name}={value!r}"]
    proc = subprocess.run(args, env=host_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, (fmu.name, proc.returncode, proc.stderr[-3000:])
    assert "abort" not in proc.stderr.lower() and "panicked" not in proc.stderr
    header, *rows = out.read_text().splitlines()
    names = [n.strip('"') for n in header.split(",")]
    return np.rec.fromarrays(np.array([[float(x) for x in row.split(",")] for row in rows]).T, names=names)


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_validates_and_runs_alone_in_fmpy_and_in_fmi_sim(kind, kit, fmi_sim, tmp_path):
    fmu = kit[kind]
    assert validate_fmu(str(fmu)) == []
    for label, starts in (("defaults", {}), ("given starts", STARTS[kind])):
        theirs = fmpy.simulate_fmu(str(fmu), stop_time=STOP, output_interval=STEP, start_values=starts)
        native = _fmi_sim(fmi_sim, fmu, tmp_path / f"{label}.csv", starts)
        outputs = [n for n in theirs.dtype.names if n != "time"]
        assert len(native) == len(theirs) == round(STOP / STEP) + 1, label
        np.testing.assert_allclose(native["time"], theirs["time"], atol=1e-12)
        for name in outputs:  # the hosts' step sizes differ in the last bits; adaptive steps amplify that
            np.testing.assert_allclose(native[name], theirs[name], rtol=1e-7, atol=1e-12, err_msg=f"{label} {name}")
        assert all(np.all(np.isfinite(theirs[n])) for n in outputs)
        if starts:  # the starts were applied: something moved or pushed
            assert max(np.abs(theirs[n]).max() for n in outputs) > 1e-3, kind


def test_the_sensors_fmu_alone_sees_the_bundled_corridor(kit):
    """Defaults: the corridor's walls at y = +/-0.3 m, the body at the origin along x, the
    pairs aiming at 45 and 90 degrees: 0.3 / sin 45 and 0.3 m on either side."""
    r = fmpy.simulate_fmu(str(kit["Sensors4L1x2"]), stop_time=0.05, output_interval=0.01)
    for side in ("left", "right"):
        np.testing.assert_allclose(r[f"sensor[1].{side}"], 0.3 / math.sin(math.radians(45)), rtol=1e-12)
        np.testing.assert_allclose(r[f"sensor[2].{side}"], 0.3, rtol=1e-12)
    np.testing.assert_allclose(r["clearance"], 0.3, rtol=1e-12)  # a thin body on the midline

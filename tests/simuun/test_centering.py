"""The centering behaviour (report section 5, eq. 4-5): the controller on its own, as an FMU,
and the closed loop of body, drag, shape control, sensors and controller between walls.

Closed-loop runs use the bundled layouts (``fmus/sensors/layouts``): a straight corridor 0.6 m
wide, and the maze, a passage 0.6 m wide with bends of 45, -90 and 45 degrees of radius
12 m. The CPG swimmer runs under the report's gain k = 0.029 (q = 1, sensors at +/-45 and
+/-90 degrees on the head, range 1 m).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fmpy import read_model_description
from fmpy.validation import validate_fmu

from simuun.build import FmuSpec, build_fmu
from fmus.cpg.centering import MovingAverage, distance_metric, offset_law, tonic_inputs
from orchestrator import simulate
from simuun.metrics import centering_metrics
from simuun.cli import main
from simuun.swimmers import Centering

from conftest import fmu_instance

# -- eq. 4-5 by hand ------------------------------------------------------------------


def test_distance_metric_is_eq_5():
    # left sums to 0.2 + 0.3 = 0.5 m, right to 1.0 + 1.0 = 2 m
    assert distance_metric([0.2, 0.3], [1.0, 1.0], [1.0, 1.0]) == pytest.approx(1 / 0.5 - 1 / 2.0)
    # weights: q = (2, 0) keeps only the first pair, doubled
    assert distance_metric([0.2, 0.3], [1.0, 1.0], [2.0, 0.0]) == pytest.approx(1 / 0.4 - 1 / 2.0)
    assert distance_metric([0.4, 0.4], [0.4, 0.4], [1.0, 1.0]) == 0.0          # centred: no drive
    assert distance_metric([0.0, 0.0], [1.0, 1.0], [1.0, 1.0], d_min=0.01) == pytest.approx(100 - 0.5)


def test_a_nearer_left_wall_drives_the_right_side_harder():
    s = distance_metric([0.1, 0.14], [0.5, 0.7], [1, 1])
    assert s > 0
    left, right = tonic_inputs(s, k=0.029)
    assert left == pytest.approx(1 - 0.029 * s) and right == pytest.approx(1 + 0.029 * s)
    assert tonic_inputs(100.0, k=0.029, limit=1.0) == (0.0, 2.0)   # |k S| limited
    assert offset_law(s, 0.0, k_psi=0.01, tau=0.0, psi_max=1.0) == pytest.approx(-0.01 * s)
    assert offset_law(1e6, 0.0, k_psi=0.01, tau=0.0, psi_max=0.3) == -0.3
    assert offset_law(1.0, -2.0, k_psi=0.1, tau=0.5, psi_max=1.0) == pytest.approx(0.0)


def test_moving_average_weights_each_sample_by_the_time_it_was_held():
    avg = MovingAverage(window=1.0)
    assert avg.add(2.0, 0.5) == 2.0
    assert avg.add(4.0, 0.25) == pytest.approx((2 * 0.5 + 4 * 0.25) / 0.75)
    assert avg.add(0.0, 0.5) == pytest.approx((2 * 0.25 + 4 * 0.25 + 0 * 0.5) / 1.0)   # the oldest clipped
    assert MovingAverage(0.0).add(7.0, 0.1) == 7.0


# -- the controller FMU ------------------------------------------------------------------

@pytest.fixture(scope="module")
def controller(fmu_dir):
    return build_fmu(FmuSpec("centering", 7, sensors=(1, 1)), fmu_dir)


def _instance(path, unzip, window: float = 0.0):
    md = read_model_description(str(path))
    fmu, vr = fmu_instance(path, unzip, "centering", {"window": window})
    return fmu, vr, [u.variable.name for u in md.outputs], md


def test_sensors_and_controller_fmus_pass_fmpy_validation(controller, fmu_dir):
    sensors = build_fmu(FmuSpec("sensors", 7, sensors=(1, 1)), fmu_dir)
    for path in (sensors, controller):
        assert validate_fmu(str(path)) == [], path.name


def test_controller_fmu_computes_eq_4_5_and_holds_them_over_a_step(controller, tmp_path):
    fmu, vr, outputs, md = _instance(controller, tmp_path)
    assert all(not u.dependencies for u in md.outputs)    # outputs are held state: no feedthrough
    fmu.setReal([vr["sensor[1].left"], vr["sensor[2].left"], vr["sensor[1].right"], vr["sensor[2].right"]],
                [0.2, 0.3, 1.0, 1.0])
    before = dict(zip(outputs, fmu.getReal([vr[n] for n in outputs])))
    assert before["tonic_left"] == before["tonic_right"] == 1.0          # nothing sampled yet
    fmu.doStep(0.0, 0.01)
    after = dict(zip(outputs, fmu.getReal([vr[n] for n in outputs])))
    s = 1 / 0.5 - 1 / 2.0
    assert after["S"] == pytest.approx(s)
    assert after["tonic_left"] == pytest.approx(1 - 0.029 * s)
    assert after["tonic_right"] == pytest.approx(1 + 0.029 * s)
    fmu.setReal([vr["sensor[1].left"]], [1.0])                           # new reading: held until the next step
    assert fmu.getReal([vr["S"]])[0] == pytest.approx(s)
    fmu.terminate()
    fmu.freeInstance()


def test_controller_state_holds_its_averages(controller, tmp_path):
    fmu, vr, outputs, _ = _instance(controller, tmp_path, window=0.05)
    inputs = [vr[f"sensor[{j}].{side}"] for side in ("left", "right") for j in (1, 2)]

    def run(t0, steps):
        out = []
        for k in range(steps):
            t = t0 + 0.01 * k
            fmu.setReal(inputs, [0.3 + 0.1 * math.sin(7 * t), 0.4, 0.5, 0.6 + 0.1 * math.cos(5 * t)])
            fmu.doStep(t, 0.01)
            out.append(fmu.getReal([vr[n] for n in outputs]))
        return np.array(out)

    run(0.0, 30)
    state = fmu.getFMUstate()
    first = run(0.3, 30)
    fmu.setFMUstate(state)
    np.testing.assert_array_equal(run(0.3, 30), first)
    assert np.ptp(first[:, outputs.index("S")]) > 0.01                # the average did move
    fmu.terminate()
    fmu.freeInstance()


# -- closed loop between walls ----------------------------------------------------------

def _run(fmu_dir, **setup):
    centering = Centering(**setup)
    result = simulate(centering.system(fmu_dir), centering.settings())
    return result, centering_metrics(result)


def _path_offset(result: np.ndarray, t0: float, t1: float) -> float:
    """Mean distance (m) of the head's path from the midline over [t0, t1]: the signed
    offset averaged over each second (one period of the explicit gait, about three of the
    CPG), which removes the head's sway of a few centimetres within each period."""
    t, offset = result["time"], result["sensors.head_offset"]
    blocks = [offset[(t >= a) & (t < a + 1.0)].mean() for a in np.arange(t0, t1 - 0.5, 1.0)]
    return float(np.mean(np.abs(blocks)))


# Convergence in the corridor, started 0.15 m left of the midline: the run's length (s),
# and the law switched off (k = 0 for the CPG, k_psi = 0 for the explicit gait).
CONVERGES_WITHIN = {"cpg": 80.0,         # about 260 cycles of the CPG's 3.3 Hz rhythm
                    "explicit": 60.0}    # 60 cycles of the 1 Hz gait
NO_LAW = {"cpg": {"k": 0.0}, "explicit": {"k_psi": 0.0}}
# The maze: exit at about 175 s (CPG) and 290 s (explicit gait)
MAZE_RUN = {"cpg": 185.0, "explicit": 320.0}


@pytest.mark.parametrize("noise", [0.0, 0.02], ids=["exact", "noisy"])
@pytest.mark.parametrize("control", ["cpg", "explicit"])
def test_swimmer_converges_to_the_corridor_midline(fmu_dir, control, noise):
    """The CPG swimmer under the report's gain k = 0.029; the explicit one under psi's law."""
    run = CONVERGES_WITHIN[control]
    result, metrics = _run(fmu_dir, walls="corridor", control=control, start_offset=0.15, noise=noise,
                           stop_time=run)
    first, last = abs(result["sensors.head_offset"][0]), _path_offset(result, run - 10, run)
    assert first == pytest.approx(0.15, abs=0.01)
    assert last < 0.2 * first, (first, last)           # shrinks by more than 80 %
    assert not metrics.touched and metrics.min_clearance > 0.03, metrics


@pytest.mark.parametrize("control", ["cpg", "explicit"])
def test_swimmer_keeps_its_offset_without_the_law(fmu_dir, control):
    result, metrics = _run(fmu_dir, walls="corridor", control=control, start_offset=0.15, stop_time=30.0,
                           **NO_LAW[control])
    first, last = abs(result["sensors.head_offset"][0]), _path_offset(result, 20, 30)
    assert last > 0.8 * first, (first, last)
    assert metrics.mean_offset > 0.1


@pytest.mark.parametrize("noise", [0.0, 0.02], ids=["exact", "noisy"])
@pytest.mark.parametrize("control", ["cpg", "explicit"])
def test_swimmer_passes_every_bend_of_the_maze_without_touching(fmu_dir, control, noise):
    result, metrics = _run(fmu_dir, walls="maze", control=control, noise=noise, seed=3, stop_time=MAZE_RUN[control])
    assert metrics.reached_exit, metrics
    assert not metrics.touched and metrics.min_clearance > 0.01, metrics
    heading = np.unwrap(result["body.link[4].theta"])            # it turned through every bend
    assert np.max(heading) > math.radians(35) and np.min(heading) < math.radians(-35)


# -- the CLI and the SSP file -------------------------------------------------------------

def test_centering_ssp_runs_with_simuun_run_and_gives_figures_and_summary(tmp_path, fmu_dir, capsys):
    ssp = tmp_path / "centering.ssp"
    assert main(["centering", "--walls", "corridor", "--start-offset", "0.1", "--stop-time", "4",
                 "--ssp", str(ssp), "--no-run", "--fmu-dir", str(fmu_dir)]) == 0
    capsys.readouterr()
    assert main(["run", str(ssp), "--out", str(tmp_path / "c.csv"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["reached_exit"] is False and summary["touched"] is False
    assert 0.1 < summary["min_clearance"] < 0.3
    assert summary["mean_offset"] == pytest.approx(0.1, abs=0.03)
    for kind in ("path", "sensors", "control"):
        assert (tmp_path / f"c_{kind}.png").stat().st_size > 10_000
    # the same set-up run directly gives the same result, also from rows 0.5 s apart (the
    # least clearance is the FMU's running minimum over every step)
    assert main(["centering", "--walls", "corridor", "--start-offset", "0.1", "--stop-time", "4", "--json",
                 "--output-interval", "0.5", "--out", str(tmp_path / "d.csv"), "--fmu-dir", str(fmu_dir)]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert len((tmp_path / "d.csv").read_text().splitlines()) == 1 + 9      # header, t = 0, 0.5, ..., 4
    assert direct["min_clearance"] == pytest.approx(summary["min_clearance"], rel=1e-12)


@pytest.mark.parametrize("args, fragment", [
    (["--walls", "no_such_layout.json"], "walls 'no_such_layout.json': no such file"),
    (["--range", "-1"], "range must be non-negative, got -1.0"),
])
def test_centering_bad_input_is_one_line(args, fragment, tmp_path, fmu_dir, capsys):
    code = main(["centering", *args, "--stop-time", "1", "--out", str(tmp_path / "x.csv"), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err.strip()
    assert code == 1 and fragment in err and "\n" not in err, err

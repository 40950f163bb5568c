"""The command line's tools around a run: --outputs, info, plot, the eel presets, and the
Python API giving the command's numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.ssp.ssd import read_ssd
from fmpy.util import read_csv
from test_cli import one_line_error, simuun

from orchestrator.results import read_metadata
from orchestrator.ssp import write_ssp
from simuun.cli import main
from simuun.swimmers import Swimmer


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out)


def test_outputs_records_only_the_chosen_columns_and_the_figures_stay(tmp_path, fmu_dir, capsys):
    run = ["swim", "--stop-time", "4", "--json", "--fmu-dir", str(fmu_dir)]
    assert main([*run, "--out", str(tmp_path / "all.csv")]) == 0
    full = _json(capsys)
    csv = tmp_path / "some.csv"
    assert main([*run, "--out", str(csv), "--outputs", "body.link[4].* body.com.*"]) == 0
    some = _json(capsys)
    result = read_csv(csv)
    assert result.dtype.names == (
        "time",
        *(f"body.link[4].{q}" for q in ("x", "y", "theta", "vx", "vy", "omega")),
        *(f"body.com.{q}" for q in ("x", "y", "vx", "vy")),
    )
    assert some["U"] == full["U"]  # the metrics still see what they need
    np.testing.assert_array_equal(result["body.link[4].x"], read_csv(tmp_path / "all.csv")["body.link[4].x"])
    metadata = read_metadata(csv)
    assert metadata["body.link[4].vx"]["unit"] == "m/s" and metadata["time"]["unit"] == "s"
    assert metadata["body.com.x"]["description"].startswith("centre of mass")
    assert (tmp_path / "some.png").stat().st_size > 10_000  # the trajectories too


def test_outputs_of_a_system_without_roles_and_a_pattern_that_matches_nothing(tmp_path, fmu_dir):
    system = Swimmer(coupling="separate").system(fmu_dir)  # the drag model's forces to record
    system.annotations.clear()  # as a system from another tool: no roles, no figures
    ssp = write_ssp(system, tmp_path / "plain.ssp", {"stop_time": 0.5, "step": 0.01})
    csv = tmp_path / "drag.csv"
    proc = simuun("run", str(ssp), "--out", str(csv), "--outputs", "drag.link[*].f*", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert read_csv(csv).dtype.names == ("time", *(f"drag.link[{i}].{q}" for i in range(1, 8) for q in ("fx", "fy")))
    one_line_error(
        simuun("run", str(ssp), "--outputs", "nosuch.*", cwd=tmp_path), "'nosuch.*' matches no numeric output"
    )
    one_line_error(
        simuun("run", str(ssp), "--outputs", "drag.lambda_t", cwd=tmp_path), "'drag.lambda_t' is not a numeric output"
    )


def test_info_lists_an_fmu_s_variables_as_its_model_description_declares(fmu_dir, capsys):
    body = Swimmer().system(fmu_dir).components["body"].fmu
    assert main(["info", str(body), "--json"]) == 0
    found = _json(capsys)
    rows = {v["name"]: v for v in found["variables"]}
    assert len(rows) == len(read_model_description(str(body)).modelVariables)
    assert {k: rows["link[1].mass"][k] for k in ("causality", "type", "unit", "start")} == {
        "causality": "parameter",
        "type": "Real",
        "unit": "kg",
        "start": "0.1",
    }
    assert rows["joint[2].torque"]["causality"] == "output" and rows["joint[2].torque"]["unit"] == "N.m"
    assert found["model_identifier"] == "BodyChain7Prescribed" and found["can_get_and_set_fmu_state"]
    assert main(["info", str(body)]) == 0
    text = capsys.readouterr().out
    assert "BodyChain7Prescribed" in text and "link[1].mass" in text and "kg" in text


def test_info_of_a_system_gives_components_connections_and_parameter_sets(tmp_path, fmu_dir, capsys):
    system = Swimmer(coupling="separate").system(fmu_dir)  # three components
    ssp = write_ssp(
        system,
        tmp_path / "s.ssp",
        {"stop_time": 2.0},
        parameter_sets={"rough": {"drag.lambda_t": 10.0, "drag.lambda_n": 1.0}},
    )
    assert main(["info", str(ssp), "--json"]) == 0
    found = _json(capsys)
    assert [c["name"] for c in found["components"]] == ["gait", "body", "drag"]
    assert len(found["connections"]) == len(read_ssd(str(ssp)).system.connections)
    assert found["parameter_sets"] == {"rough": {"drag.lambda_t": 10.0, "drag.lambda_n": 1.0}}
    drag = {v["name"]: v for v in found["components"][2]["variables"]}
    # the FMU copy in the file starts from the value bound, as the binding says
    assert drag["lambda_n"]["value"] == 10.0 and drag["lambda_n"]["start"] == "10.0"
    assert found["settings"]["stop_time"] == "2.0"
    assert main(["info", str(ssp)]) == 0
    text = capsys.readouterr().out
    assert "drag -> body: link[*].{fx,fy,torque} (21)" in text
    assert "rough: drag.lambda_t = 10.0, drag.lambda_n = 1.0" in text
    one_line_error(simuun("info", str(tmp_path / "none.fmu")), "none.fmu")


def test_plot_draws_chosen_columns_and_refuses_a_name_it_does_not_have(tmp_path, fmu_dir):
    csv = tmp_path / "r.csv"
    assert main(["swim", "--stop-time", "2.5", "--out", str(csv), "--fmu-dir", str(fmu_dir), "--json"]) == 0
    proc = simuun("plot", str(csv), "body.link[*].x", "body.com.vx", "--out", str(tmp_path / "p.png"))
    assert proc.returncode == 0, proc.stderr
    assert "8 columns drawn" in proc.stdout
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    one_line_error(simuun("plot", str(csv), "body.link[9].x"), "r.csv", "no column matches 'body.link[9].x'")


def _lateral_amplitude(result: np.ndarray, n: int, length: float, periods: float) -> np.ndarray:
    """Peak-to-peak sideways excursion of the head tip, the joints and the tail tip (over
    the last ``periods`` seconds, about the centre of mass's straight path), as a fraction
    of the body length."""
    t = result["time"]
    w = t >= t[-1] - periods
    link = {q: np.column_stack([result[f"body.link[{i}].{q}"][w] for i in range(1, n + 1)]) for q in "xy"}
    theta = np.column_stack([result[f"body.link[{i}].theta"][w] for i in range(1, n + 1)])
    half = 0.5 * length * np.stack((np.cos(theta), np.sin(theta)))  # e_i points to the head
    points = [np.concatenate(([link[q][:, 0] + half[k][:, 0]], (link[q] - half[k]).T)).T for k, q in enumerate("xy")]
    com = np.array([link["x"].mean(axis=1), link["y"].mean(axis=1)])
    direction = (com[:, -1] - com[:, 0]) / np.linalg.norm(com[:, -1] - com[:, 0])
    normal = np.array([-direction[1], direction[0]])
    side = points[0] * normal[0] + points[1] * normal[1] - (normal @ com)[:, None]
    return np.ptp(side, axis=0) / (n * length)


@pytest.mark.parametrize("preset", ["eel", "eel-backward"])
def test_eel_presets_swim_as_d_aout_and_aerts_describe(preset, tmp_path, fmu_dir, capsys):
    """Forward: head first, the head barely yaws, the tail tip sweeps about 15 % of the
    body length; backward: tail first, about the same amplitude all along the body."""
    csv = tmp_path / "eel.csv"
    assert main(["swim", "--preset", preset, "--json", "--out", str(csv), "--fmu-dir", str(fmu_dir)]) == 0
    figures = _json(capsys)
    assert figures["U"] > 0.1 and figures["frequency"] == pytest.approx(2.0, rel=1e-6)
    result = read_csv(csv)
    assert len([n for n in result.dtype.names if n.endswith(".theta")]) == 20
    head = np.array([result["body.link[1].x"], result["body.link[1].y"]])
    travel = head[:, -1] - head[:, len(result) // 2]
    axis = np.array([np.cos(result["body.link[1].theta"][-1]), np.sin(result["body.link[1].theta"][-1])])
    amplitude = _lateral_amplitude(result, 20, 0.011, 1.0)
    if preset == "eel":
        assert travel @ axis > 0  # head first
        assert 0.12 < amplitude[-1] < 0.18 and amplitude[0] < amplitude[-1] / 2.5
    else:
        assert travel @ axis < 0  # tail first
        assert amplitude.min() > 0.07 and amplitude.max() / amplitude.min() < 1.8


def test_preset_options_override_it_and_the_cpg_is_refused(tmp_path, fmu_dir, capsys):
    assert (
        main(
            [
                "swim",
                "--preset",
                "eel",
                "--frequency",
                "1",
                "--stop-time",
                "4",
                "--json",
                "--out",
                str(tmp_path / "a.csv"),
                "--fmu-dir",
                str(fmu_dir),
            ]
        )
        == 0
    )
    assert _json(capsys)["frequency"] == pytest.approx(1.0, rel=1e-6)
    one_line_error(
        simuun("swim", "--preset", "eel", "--control", "cpg", "--fmu-dir", str(fmu_dir), cwd=tmp_path),
        "--preset eel swims with the explicit gait",
    )

"""Parameter sweeps: cases, the table, failures, resuming after a kill, Dask, and agreement
with single runs, from the command line (``simuun sweep``, values in its units: degrees for
angles) and from Python (:func:`simuun.sweep` on model objects, radians). Runs are short
(3-4 s simulated) and few."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from fmpy.util import read_csv

from orchestrator.errors import SimuunError
from orchestrator.ssp import write_ssp
from simuun import Centering, CpgSwimmer, Swimmer, sweep
from simuun.cli import main
from simuun.cli.options import parse_values
from simuun.studies import results_name, run_sweep
from simuun.tables import Table, read_table

FIGURES = ("U", "V", "efficiency", "heading_rate", "frequency", "wavelength")


def one_line(capsys) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1, err
    return err[0]


@pytest.fixture(scope="module")
def grid(tmp_path_factory, fmu_dir):
    """Smooth and rough body (--cases) x two amplitudes x a good and a bad link mass, on
    two local worker processes: 8 cases, 4 of which the model refuses."""
    folder = tmp_path_factory.mktemp("grid")
    bodies = folder / "bodies.csv"
    bodies.write_text("lambda-t,lambda-n\n1,10\n10,1\n")
    argv = [
        "sweep",
        "swim",
        "--stop-time",
        "3",
        "--fmu-dir",
        str(fmu_dir),
        "--cases",
        str(bodies),
        "--vary",
        "amplitude=20,40",
        "--vary",
        "link-mass=0.1,-1",
        "--workers",
        "2",
        "--out",
        str(folder / "grid.csv"),
        "--json",
    ]
    proc = subprocess.run([sys.executable, "-m", "simuun.cli", *argv], capture_output=True, text=True, timeout=300)
    return proc, folder / "grid.csv", argv


def test_a_failing_case_is_recorded_and_the_others_finish(grid):
    proc, table, _ = grid
    assert proc.returncode == 1
    assert "4 of 8 cases failed" in proc.stderr and "Traceback" not in proc.stderr
    assert json.loads(proc.stdout.splitlines()[-1])["failed"] == 4
    t = read_table(table)
    # the columns are the fields varied, in the model's units: the amplitudes in radians
    assert list(t.columns[:4]) == ["lambda_t", "lambda_n", "amplitude", "link_mass"]
    assert len(t) == 8 and sorted(set(t["amplitude"])) == [math.radians(20), math.radians(40)]
    bad = t["link_mass"] == -1
    assert set(t["status"][bad]) == {"error"}
    assert all("link_mass must be positive, got -1 kg" in e for e in t["error"][bad])
    assert t["U"][bad].isna().all()
    good = ~bad
    assert set(t["status"][good]) == {"ok"} and set(t["error"][good]) == {""}
    smooth = good & (t["lambda_t"] == 1)
    rough = good & (t["lambda_t"] == 10)
    # the smooth body swims against the wave, the rough one with it (report section 3.1)
    assert (t["U"][smooth] > 0.05).all() and (t["U"][rough] < 0).all()
    assert np.allclose(t["efficiency"][good], np.abs(t["U"][good] / t["V"][good]))


def test_the_sweep_gives_the_very_U_of_a_single_swim_run(grid, fmu_dir, tmp_path, capsys):
    t = read_table(grid[1])
    row = t[(t["lambda_t"] == 10) & (t["amplitude"] == math.radians(40)) & (t["link_mass"] == 0.1)].iloc[0]
    assert (
        main(
            [
                "swim",
                "--stop-time",
                "3",
                "--lambda-t",
                "10",
                "--lambda-n",
                "1",
                "--amplitude",
                "40",
                "--link-mass",
                "0.1",
                "--json",
                "--out",
                str(tmp_path / "one.csv"),
                "--fmu-dir",
                str(fmu_dir),
            ]
        )
        == 0
    )
    single = json.loads(capsys.readouterr().out)
    for name in FIGURES:
        assert row[name] == single[name], name


def test_a_dask_cluster_gives_the_local_pools_table(grid, fmu_dir, tmp_path):
    from distributed import Client, LocalCluster

    order = ["lambda_t", "amplitude", "link_mass"]
    local = read_table(grid[1]).sort_values(order).reset_index(drop=True)  # rows in the order they finished
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        table = sweep(
            Swimmer(),
            vary={"amplitude": [math.radians(20), math.radians(40)], "link_mass": [0.1, -1]},
            cases=[{"lambda_t": 1, "lambda_n": 10}, {"lambda_t": 10, "lambda_n": 1}],
            stop_time=3,
            fmu_dir=fmu_dir,
            out=tmp_path / "dask.csv",
            client=client,
        )
    table = table.sort_values(order).reset_index(drop=True)
    assert list(table.columns) == list(local.columns)
    for name in local.columns:
        if name != "wall_time_s":
            assert np.array_equal(table[name], local[name], equal_nan=local[name].dtype.kind == "f"), name


def test_resume_after_a_kill_runs_only_the_missing_cases(tmp_path, fmu_dir):
    table = tmp_path / "t.csv"
    argv = [
        sys.executable,
        "-m",
        "simuun.cli",
        "sweep",
        "swim",
        "--stop-time",
        "3",
        "--fmu-dir",
        str(fmu_dir),
        "--vary",
        "amplitude=10:80:5",
        "--workers",
        "1",
        "--out",
        str(table),
        "--json",
    ]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not table.exists() or table.read_text().count("\n") < 3):
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole sweep, as a kill of its job would
    proc.wait()
    before = table.read_text()
    lines = before.splitlines()
    assert before.endswith("\n") and 3 <= len(lines) < 16, "killed before the end"
    assert all(len(line.split(",")) == len(lines[0].split(",")) for line in lines)  # no torn row
    done = {line.split(",")[0] for line in lines[1:]}

    resumed = subprocess.run(argv + ["--resume"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    outcome = json.loads(resumed.stdout.splitlines()[-1])
    assert outcome == {**outcome, "cases": 15, "kept": len(done), "ran": 15 - len(done), "failed": 0}
    after = table.read_text()
    assert after.startswith(before)  # the finished rows stay as they were
    t = read_table(table)
    assert np.degrees(sorted(t["amplitude"])) == pytest.approx(range(10, 81, 5)) and set(t["status"]) == {"ok"}


def test_resume_continues_only_the_same_study_and_only_its_own_cases(tmp_path, fmu_dir):
    """A table records what its rows were computed under (``TABLE.csv-study.json``): resumed
    with another fixed field it is refused, naming the field, and left as it was; resumed
    with fewer cases it keeps theirs, runs none, returns only them, and keeps the other
    row in the file without counting it; 10 and 10.0 degrees are one case."""
    table = tmp_path / "t.csv"
    angles = [math.radians(a) for a in (10, 20, 30)]
    first = sweep(Swimmer(), vary={"amplitude": angles}, stop_time=3, fmu_dir=fmu_dir, workers=1, out=table)
    before = table.read_text()
    assert json.loads((tmp_path / "t.csv-study.json").read_text())["field lambda_t"] == "1.0"
    with pytest.raises(SimuunError, match="computed with field lambda_n = 10.0, this sweep has 1.0"):
        sweep(
            Swimmer(lambda_t=10.0, lambda_n=1.0),
            vary={"amplitude": angles},
            stop_time=3,
            fmu_dir=fmu_dir,
            workers=1,
            out=table,
            resume=True,
        )
    with pytest.raises(SimuunError, match="stop_time = 3, this sweep has 4"):
        sweep(Swimmer(), vary={"amplitude": angles}, stop_time=4, fmu_dir=fmu_dir, workers=1, out=table, resume=True)
    assert table.read_text() == before

    outcome = run_sweep(
        Swimmer(),
        [{"amplitude": angles[0]}, {"amplitude": angles[2]}],
        table,
        stop_time=3,
        fmu_dir=fmu_dir,
        workers=1,
        resume=True,
    )
    assert (outcome.cases, outcome.ran, outcome.kept, outcome.others) == (2, 0, 2, 1)
    assert len(read_table(table)) == 3  # nothing finished is lost
    again = sweep(
        Swimmer(),
        vary={"amplitude": [angles[0], angles[2]]},
        stop_time=3,
        fmu_dir=fmu_dir,
        workers=1,
        out=table,
        resume=True,
    )
    assert list(again["U"]) == [first["U"][0], first["U"][2]]
    with pytest.raises(SimuunError, match="case 2 repeats case 1"):
        sweep(Swimmer(), vary={"n_links": [7, 7.0]}, stop_time=3, fmu_dir=fmu_dir, workers=1)


def test_a_table_without_its_recorded_study_is_not_resumed(tmp_path, fmu_dir):
    table = tmp_path / "t.csv"
    sweep(Swimmer(), vary={"amplitude": [0.3]}, stop_time=3, fmu_dir=fmu_dir, workers=1, out=table)
    (tmp_path / "t.csv-study.json").unlink()
    with pytest.raises(SimuunError, match="t.csv-study.json is missing"):
        sweep(Swimmer(), vary={"amplitude": [0.3]}, stop_time=3, fmu_dir=fmu_dir, workers=1, out=table, resume=True)


def test_a_table_another_sweep_writes_is_refused(tmp_path, fmu_dir, capsys):
    path = tmp_path / "t.csv"
    other = Table(path, ["amplitude"])
    other.open()
    try:
        assert main(["sweep", "swim", "--vary", "amplitude=30", "--out", str(path), "--fmu-dir", str(fmu_dir)]) == 1
        message = one_line(capsys)
        assert f"another sweep (process {os.getpid()}) is writing this table" in message
    finally:
        other.close()


def test_a_system_sweep_sets_variables_and_keeps_the_scaling_law(tmp_path, fmu_dir, capsys):
    ssp = tmp_path / "swimmer.ssp"
    write_ssp(Swimmer().system(fmu_dir), ssp, Swimmer().settings())
    # U depends on the drag coefficients and the masses only through their ratio
    cases = tmp_path / "cases.csv"
    cases.write_text("body.drag.lambda_t,body.drag.lambda_n,body.link[*].mass\n1,10,0.1\n3,30,0.3\n")
    table = tmp_path / "t.csv"
    assert (
        main(["sweep", str(ssp), "--cases", str(cases), "--stop-time", "3", "--workers", "1", "--out", str(table)]) == 0
    )
    assert "2 cases: 2 run, 0 failed" in capsys.readouterr().out
    t = read_table(table)
    assert list(t.columns[:3]) == ["body.drag.lambda_t", "body.drag.lambda_n", "body.link[*].mass"]
    assert set(t["status"]) == {"ok"} and t["U"][0] == pytest.approx(t["U"][1], rel=1e-6)
    assert main(["sweep", str(ssp), "--vary", "lambda-t=1,3", "--out", str(tmp_path / "u.csv")]) == 1
    assert "a system's sweep varies component.variable values" in one_line(capsys)


def test_cpg_sweep_tables_the_joint_amplitudes_and_turns_with_the_drive(fmu_dir):
    t = sweep(CpgSwimmer(), vary={"tonic_left": [1, 1.3]}, stop_time=3, fmu_dir=fmu_dir, workers=1)
    assert set(t["status"]) == {"ok"}
    assert all(f"joint_amplitudes[{i}]" in t.columns for i in range(1, 7))
    assert (t["cpg_frequency"] > 2).all() and (t["joint_amplitudes[3]"] > math.radians(10)).all()
    assert t["heading_rate"][1] > t["heading_rate"][0] + 0.03  # a stronger left drive turns left


def test_ranges_are_inclusive_and_decimal():
    assert parse_values("a", "10:80:10") == ["10", "20", "30", "40", "50", "60", "70", "80"]
    assert parse_values("f", "0.5:2.5:0.5") == ["0.5", "1.0", "1.5", "2.0", "2.5"]
    assert parse_values("f", "0.1:0.3:0.1")[-1] == "0.3"
    assert parse_values("a", "10, 20,30") == ["10", "20", "30"]


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--vary", "amplitude=10:80"], "a range is START:STOP:STEP"),
        (["--vary", "amplitude=10:x:5"], "must be numbers"),
        (["--vary", "amplitude=10:80:0"], "STEP of a range must be positive"),
        (["--vary", "amplitude=80:10:10"], "ends (10) before it starts (80)"),
        (["--vary", "amplitude=10,,20"], "an empty value"),
        (["--vary", "amplitude"], "not of the form OPTION=VALUES"),
        (["--vary", "ampltude=10"], "no option --ampltude; did you mean amplitude?"),
        (["--vary", "amplitude=10", "--vary", "amplitude=20"], "'amplitude' is varied twice"),
        (["--vary", "lambda-t=1", "--vary", "lambda_t=2"], "'lambda_t' is varied twice"),
        (["--vary", "amplitude=10,10"], "case 2 repeats case 1"),
        (["--vary", "amplitude=200"], "--amplitude '200': 200 degrees is more than 180 in magnitude"),
        (["--vary", "gait=walking"], "--gait 'walking': give one of travelling, rotation, parking"),
        (["--vary", "amplitude=10", "--plot", "x.png"], "--plot writes the files of one run"),
        ([], "nothing to sweep"),
    ],
)
def test_bad_sweeps_get_one_line_errors(args, fragment, tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["sweep", "swim", *args, "--out", str(out)]) == 1
    assert fragment in one_line(capsys)
    assert not out.exists()


def test_a_bad_cases_file_and_an_unknown_study_get_one_line_errors(tmp_path, capsys):
    cases = tmp_path / "cases.csv"
    cases.write_text("lambda-t,lambda-n\n1,10\n10\n")
    assert main(["sweep", "swim", "--cases", str(cases), "--out", str(tmp_path / "t.csv")]) == 1
    assert "cases.csv: line 3: 1 values for 2 columns" in one_line(capsys)
    assert main(["sweep", "walk", "--vary", "a=1", "--out", str(tmp_path / "t.csv")]) == 1
    assert "'walk' is neither a command a sweep can run (centering, crawl, swim)" in one_line(capsys)


def test_a_centering_sweep_tables_the_passage(fmu_dir):
    # the report's gain, under which the swimmer keeps most of its start offset over 4 s
    t = sweep(
        Centering.report(walls="corridor"), vary={"start_offset": [0, 0.1]}, stop_time=4, fmu_dir=fmu_dir, workers=1
    )
    assert set(t["status"]) == {"ok"} and (t["min_clearance"] > 0).all() and (t["touched"] == 0).all()
    assert t["exit_time"].isna().all() and (t["reached_exit"] == 0).all()  # 31 m of corridor
    assert t["mean_offset"][1] > t["mean_offset"][0] + 0.05  # started 0.1 m off the midline


def test_the_fmus_are_built_once_before_the_workers_start(tmp_path):
    fmus = tmp_path / "fmus"
    table = sweep(
        Swimmer(),
        vary={"amplitude": np.radians([20, 40, 60])},
        stop_time=3,
        fmu_dir=fmus,
        workers=2,
        out=tmp_path / "t.csv",
    )
    assert set(table["status"]) == {"ok"}
    built = sorted(fmus.glob("*.fmu"))
    assert [p.name for p in built] == ["BodyChain7Prescribed.fmu", "Gait7.fmu"]  # the body carries its drag
    # the lock is taken after the parent set up the first case; no worker wrote an FMU since
    started = (tmp_path / ".t.csv.lock").stat().st_mtime
    assert max(p.stat().st_mtime for p in built) <= started


def test_a_crawl_sweep_runs_each_case_as_simuun_crawl_does(tmp_path, fmu_dir, capsys):
    """Two friction coefficients in one process; a case's U is simuun crawl's to the last digit,
    a bad coefficient is recorded as the friction law's error, and each case's results are
    in a file named by its values."""
    table, results = tmp_path / "crawl.csv", tmp_path / "results"
    common = ["--stop-time", "3", "--fmu-dir", str(fmu_dir)]
    assert (
        main(
            [
                "sweep",
                "crawl",
                *common,
                "--vary",
                "mu-n=0.3,-1",
                "--workers",
                "1",
                "--out",
                str(table),
                "--results",
                str(results),
            ]
        )
        == 1
    )
    capsys.readouterr()
    t = read_table(table).set_index("friction.mu_n")  # the refused case's row comes first
    assert list(t["status"][[0.3, -1]]) == ["ok", "error"]
    assert "friction: mu_n must be a non-negative number, got -1" in t["error"][-1]
    assert t["results"][0.3] == results_name({"friction.mu_n": 0.3}) and t["results"][-1] == ""
    assert read_csv(results / t["results"][0.3])["time"][-1] == pytest.approx(3.0)
    assert main(["crawl", *common, "--mu-n", "0.3", "--json", "--out", str(tmp_path / "one.csv")]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert {"U", "V", "efficiency", "heading_rate", "wall_time_s"} <= set(figures)
    assert figures["efficiency"] == pytest.approx(abs(figures["U"] / figures["V"]), rel=1e-12)
    assert t["U"][0.3] == figures["U"] != 0

"""The report's studies through `simuun experiment`: files written, and the physics the
figures show (short runs: the grids of Figs. 10 and 11 are left to the benchmark)."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.util import read_csv

from simuun.cli import main
from simuun.experiments import EEL_LENGTH
from simuun.metrics import body_points, lateral_amplitudes, link_positions, mean_paths, path_offset, swimming_metrics
from simuun.roles import Roles
from simuun.sweeps import read_table
from simuun.swimmers import Swimmer


def test_fig12_rough_body_distal_links_follow_an_offset_mean_path(tmp_path, fmu_dir):
    assert main(["experiment", "fig12", "--out", str(tmp_path), "--stop-time", "8", "--workers", "2",
                 "--fmu-dir", str(fmu_dir)]) == 0
    assert (tmp_path / "fig12.png").stat().st_size > 10_000
    table = read_table(tmp_path / "fig12.csv")   # in the order the cases finished
    offsets, turning = {}, {}
    for row in table:
        body = "smooth" if row["lambda-t"] == 1 else "rough"
        turning[body] = abs(row["heading_rate"])
        result = read_csv(tmp_path / "fig12_results" / row["results"])
        x, y = link_positions(result, Roles(body="body", links=7))
        xm, ym = mean_paths(result["time"], x, y, 1.0)
        offsets[body] = path_offset(xm, ym, 6, 3)
    # report section 4: "in rough-body locomotion, the mean path of distal links has a distinct offset"
    assert offsets["rough"] > 5 * offsets["smooth"]
    # and turning is more efficient for the smooth body
    assert turning["smooth"] > 3 * turning["rough"]


def test_fig18_eel_forward_and_backward_as_daout_and_aerts_describe(tmp_path, fmu_dir):
    assert main(["experiment", "fig18", "--out", str(tmp_path), "--stop-time", "4", "--workers", "2",
                 "--fmu-dir", str(fmu_dir)]) == 0
    assert (tmp_path / "fig18.png").stat().st_size > 10_000
    table = read_table(tmp_path / "fig18.csv")
    system = Swimmer.eel().system(fmu_dir)   # the same body: its roles and link lengths
    profiles, head_first = {}, {}
    for row in table:
        name = {"eel": "forward", "eel-backward": "backward"}[row["preset"]]
        result = read_csv(tmp_path / "fig18_results" / row["results"])
        m = swimming_metrics(result, system)
        points = body_points(result, system)
        profiles[name] = lateral_amplitudes(result["time"], points, m.window) / EEL_LENGTH
        w = result["time"] >= m.window[0]
        travel = points[w][-1].mean(axis=0) - points[w][0].mean(axis=0)
        head_first[name] = float(travel @ (points[w][:, 0] - points[w][:, -1]).mean(axis=0)) > 0
        assert row["U"] > 0   # both ways the wave runs opposite to the swimming direction
    assert head_first == {"forward": True, "backward": False}
    forward, backward = profiles["forward"], profiles["backward"]
    # forward: little at the head, growing to about 15 % of L at the tail tip
    assert forward[0] < 0.4 * forward[-1] and forward[-1] == pytest.approx(0.15, rel=0.25)
    # backward: about uniform along the body, near the forward tail-tip amplitude
    assert backward.max() < 1.4 * backward.min() and np.mean(backward) == pytest.approx(0.15, rel=0.25)


"""Pictures of a run (the trajectory plot and the swimming animation) and of the report's
studies drawn from their tables (simuun.study_figures)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pandas
import pytest
from matplotlib.colors import to_hex
from PIL import Image

from orchestrator.errors import SimuunError
from simuun import study_figures
from simuun.figures import animate_body, plot_trajectories, save_figure
from simuun.roles import Roles

THREE_LINKS = Roles(body="body", links=3)


def _straight_swim(duration: float, dt: float = 0.01) -> np.ndarray:
    """A three-link body gliding along x at 0.1 m/s, as a result table."""
    t = np.arange(0.0, duration + dt / 2, dt)
    names = ["time"] + [f"body.link[{i}].{c}" for i in (1, 2, 3) for c in ("x", "y")]
    result = np.zeros(len(t), dtype=[(n, float) for n in names])
    result["time"] = t
    for i in (1, 2, 3):
        result[f"body.link[{i}].x"] = 0.1 * t - 0.1 * (i - 1)
    return result


def test_animation_has_one_frame_per_tick_at_the_chosen_speed(tmp_path):
    gif = animate_body(_straight_swim(2.0), THREE_LINKS, tmp_path / "swim.gif", fps=10, speed=2.0)
    with Image.open(gif) as image:
        assert image.format == "GIF"
        assert image.n_frames == 11  # 2 s played at 2x real time, 10 frames a second


def test_long_runs_are_capped_at_max_frames(tmp_path):
    gif = animate_body(_straight_swim(5.0), THREE_LINKS, tmp_path / "swim.gif", fps=25, max_frames=30)
    with Image.open(gif) as image:
        assert image.n_frames == 30


def test_animation_refuses_other_formats(tmp_path):
    with pytest.raises(SimuunError, match=r"swim\.mp4: animations are written as \.gif"):
        animate_body(_straight_swim(0.5), THREE_LINKS, tmp_path / "swim.mp4")


def test_trajectory_plot_is_written(tmp_path):
    png = plot_trajectories(_straight_swim(1.0), THREE_LINKS, tmp_path / "t.png")
    assert png.stat().st_size > 5_000


def _fig10_table() -> pandas.DataFrame:
    """A table like Fig. 10's sweep gives (no simulation): U linear in f, of either sign by body."""
    rows = [
        {
            "lambda_t": lt,
            "lambda_n": ln,
            "frequency": f,
            "amplitude": math.radians(a),
            "U": sign * f * a / 400,
            "efficiency": a / 200,
            "status": "ok",
        }
        for lt, ln, sign in ((1.0, 10.0, 1), (10.0, 1.0, -1))
        for f in (0.5, 1.0)
        for a in (30, 45, 70)
    ]
    return pandas.DataFrame(rows)


def test_fig10_efficiency_legend_names_the_bodies_not_a_frequency_colour():
    a, b, _ = study_figures.fig10(_fig10_table()).axes
    drawn = [line for line in b.lines if len(line.get_xdata())]
    # (b)'s lines take (a)'s colour for their frequency
    assert [to_hex(line.get_color()) for line in drawn] == [to_hex(line.get_color()) for line in a.lines[:4]]
    legend = b.get_legend()
    assert [text.get_text() for text in legend.get_texts()] == ["smooth body", "rough body"]
    frequency_colours = {to_hex(line.get_color()) for line in drawn}
    for handle, line in zip(legend.legend_handles, drawn[::2]):
        # the body legend shows the body's line style, in a colour no frequency has
        assert to_hex(handle.get_color()) not in frequency_colours
        assert (handle.get_linestyle(), handle.get_marker()) == (line.get_linestyle(), line.get_marker())
    assert list(a.lines[0].get_xdata()) == pytest.approx([30, 45, 70])  # radians in the table, degrees drawn


def test_fig11_legend_stands_off_the_curves(tmp_path):
    rows = [
        {
            "lambda_t": g / math.sqrt(r),
            "lambda_n": g * math.sqrt(r),
            "amplitude": math.radians(a),
            "U": (0.1 if r > 1 else -0.1) * a / 35,
            "V": 0.5,
            "status": "ok",
        }
        for r in (0.1, 1, 10)
        for g in (1.0, math.sqrt(10))
        for a in (35, 70)
    ]
    fig = study_figures.fig11(pandas.DataFrame(rows))
    save_figure(fig, tmp_path / "fig11.png")
    (ax,) = fig.axes
    renderer = fig.canvas.get_renderer()
    legend, axes, whole = ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer), fig.bbox
    assert not legend.overlaps(axes)
    assert whole.x0 <= legend.x0 and legend.x1 <= whole.x1  # and within the picture, not cut off
    assert len(ax.get_legend().get_texts()) == 2 * 2 + 2  # a line per level and amplitude, and |V|


def test_study_figures_are_drawn_without_pyplot(tmp_path):
    script = (
        "import sys, math, pandas\n"
        "from simuun.experiments import EXPERIMENTS\n"
        f"table = pandas.DataFrame({_fig10_table().to_dict('list')!r})\n"
        f"EXPERIMENTS['fig10'].draw(table, {str(tmp_path / 'fig10.png')!r})\n"
        "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot was imported'\n"
    )
    subprocess.run([sys.executable, "-c", script], check=True)
    with Image.open(tmp_path / "fig10.png") as image:
        assert image.format == "PNG" and image.width > 1000

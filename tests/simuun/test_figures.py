"""Pictures of a run: the trajectory plot and the swimming animation."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from orchestrator.errors import SimuunError
from simuun.figures import animate_body, plot_trajectories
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
        assert image.n_frames == 11          # 2 s played at 2x real time, 10 frames a second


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

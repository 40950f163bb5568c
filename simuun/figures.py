"""Pictures of a run: link trajectories with body snapshots (like the report's Fig. 12), an
animation of the body swimming, and for runs through walls (section 5) the head's path
(Fig. 15), the sensor readings (Fig. 16) and the shape control under the controller (Fig. 17).

Every function takes the :class:`~simuun.roles.Roles` of the system that ran, which say
which columns to draw, and writes its file atomically (the format follows the file's suffix).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmus.sensors.walls import Layout
from orchestrator.errors import SimuunError
from orchestrator.files import write_atomically
from orchestrator.system import System

from .metrics import appendage_segments, link_positions
from .passages import half_width, stations
from .roles import Roles


def new_figure(rows: int = 1, size: tuple[float, float] = (8, 4.5), dpi: int = 120, *, cols: int = 1):
    """A figure on the Agg canvas and its axes (``rows`` x ``cols``, row by row, one array),
    made without pyplot: importing pyplot alone takes half a second, a third of a
    ``simuun swim``. Panels stacked in one column share their time axis."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=dpi)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=rows > 1 and cols == 1, squeeze=False)
    return fig, axes.ravel()


def save_figure(fig, path: str | Path) -> Path:
    """Lay ``fig`` out and write it atomically, in the format of the file's suffix."""
    fig.tight_layout()
    # tight_layout leaves a placeholder layout engine, for which savefig lays the figure
    # out in a dry-run draw first: a third of the saving, for a layout already done
    fig.set_layout_engine(None)
    path = Path(path)
    return write_atomically(path, lambda tmp: fig.savefig(tmp, format=path.suffix.lstrip(".").lower() or "png"))


def _segments(ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y of segments (S, 2, 2) as one line broken by NaNs, for a single plot call."""
    gaps = np.full((len(ends), 1, 2), np.nan)
    line = np.concatenate((ends, gaps), axis=1).reshape(-1, 2)
    return line[:, 0], line[:, 1]


def plot_trajectories(
    result: np.ndarray, roles: Roles, path: str | Path, snapshots: int = 6, title: str | None = None
) -> Path:
    """Save a PNG (or SVG, by suffix) of every link centre's path and a few body outlines."""
    fig, (ax,) = new_figure()
    x, y = link_positions(result, roles)
    n = x.shape[1]
    from matplotlib import colormaps

    colours = colormaps["viridis"](np.linspace(0, 1, n))
    for i in range(n):
        ax.plot(x[:, i], y[:, i], lw=0.8, color=colours[i], label=f"link {i + 1}" if i in (0, n - 1) else None)
    appendages = appendage_segments(result, roles)
    for k in np.linspace(0, len(result) - 1, snapshots).astype(int):
        ax.plot(x[k], y[k], "-o", color="0.25", ms=2.5, lw=1.2, alpha=0.7)
        if appendages.shape[1]:
            ax.plot(*_segments(appendages[k]), "-", color="tab:orange", lw=1, alpha=0.8)
        ax.plot(x[k, 0], y[k, 0], "o", color="crimson", ms=4)  # the head
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    t = result["time"]
    # the paths are straight between communication points: say how far apart they are
    ax.set_title(
        title
        or f"Link trajectories ({n} links, sampled every {np.median(np.diff(t)):.3g} s); "
        f"grey: body every {(t[-1] - t[0]) / max(snapshots - 1, 1):.3g} s, red: head"
        + (", orange: parapodia" if appendages.shape[1] else "")
    )
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def animate_body(
    result: np.ndarray, roles: Roles, path: str | Path, fps: int = 25, speed: float = 1.0, max_frames: int = 400
) -> Path:
    """Save an animated GIF of the body swimming: the links as a polyline, the head in red,
    the middle link's path so far. ``speed`` > 1 plays faster than real time."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise SimuunError(f"{path}: animations are written as .gif")
    t = np.asarray(result["time"])
    x, y = link_positions(result, roles)
    frame_times = np.arange(t[0], t[-1] + 1e-12, speed / fps)
    if len(frame_times) > max_frames:
        frame_times = np.linspace(t[0], t[-1], max_frames)
    rows = np.clip(np.searchsorted(t, frame_times), 0, len(t) - 1)
    mid = (x.shape[1] - 1) // 2
    fig, (ax,) = new_figure(size=(5, 4), dpi=72)
    pad = 0.05 * max(np.ptp(x), np.ptp(y), 0.1)
    ax.set_xlim(x.min() - pad, x.max() + pad)
    ax.set_ylim(y.min() - pad, y.max() + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    (trail,) = ax.plot([], [], "-", color="0.6", lw=0.8)
    (chain,) = ax.plot([], [], "-o", color="0.2", ms=3, lw=2)
    appendages = appendage_segments(result, roles)
    (parapodia,) = ax.plot([], [], "-", color="tab:orange", lw=1.5)
    (head,) = ax.plot([], [], "o", color="crimson", ms=6)
    label = ax.set_title("")

    def draw(k: int):
        r = rows[k]
        trail.set_data(x[: r + 1, mid], y[: r + 1, mid])
        chain.set_data(x[r], y[r])
        parapodia.set_data(*_segments(appendages[r]))
        head.set_data([x[r, 0]], [y[r, 0]])
        label.set_text(f"t = {t[r]:.2f} s")
        return trail, chain, parapodia, head, label

    animation = FuncAnimation(fig, draw, frames=len(rows), blit=False)
    return write_atomically(path, lambda tmp: animation.save(tmp, writer=PillowWriter(fps=fps)))


def plot_passage(result: np.ndarray, roles: Roles, layout: Layout, path: str | Path, snapshots: int = 8) -> Path:
    """Fig. 15: the walls and the head's path through them (up to the exit), over faint
    body outlines; and, for a layout with a midline, the head's offset from it against the
    distance along it, on a scale where a few centimetres show, with the walls at +/- half
    the width (where the head cuts a corner it is nearest the corner's point, and its
    distance along stands still while its offset changes)."""
    from matplotlib.gridspec import GridSpec

    points = np.vstack(layout.walls)
    width, height = np.ptp(points, axis=0) + 1e-9
    map_height = float(np.clip(7 * height / width, 2.5, 7))
    with_offset = layout.midline is not None
    fig, _ = new_figure(size=(9, map_height + (3.0 if with_offset else 0.8)))
    fig.clear()
    grid = GridSpec(2 if with_offset else 1, 1, figure=fig, height_ratios=[map_height, 2.2] if with_offset else [1])
    ax = fig.add_subplot(grid[0])
    for k, wall in enumerate(layout.walls):
        ax.plot(wall[:, 0], wall[:, 1], "-", color="0.1", lw=2, label="walls" if k == 0 else None)
    if layout.exit is not None:
        ax.plot(layout.exit[:, 0], layout.exit[:, 1], "-", color="tab:green", lw=3, alpha=0.6, label="exit")
    if with_offset:
        assert layout.midline is not None
        ax.plot(layout.midline[:, 0], layout.midline[:, 1], "--", color="0.6", lw=0.8, label="midline")
    x, y = link_positions(result, roles)
    exited = f"{roles.sensors}.exited"
    if roles.sensors is not None and exited in (result.dtype.names or ()) and np.any(result[exited] > 0.5):
        end = int(np.argmax(result[exited] > 0.5)) + 1  # up to the exit, as the metrics are
        result, x, y = result[:end], x[:end], y[:end]
    for k in np.linspace(0, len(result) - 1, snapshots).astype(int):
        ax.plot(x[k], y[k], "-", color="0.45", lw=2.5, alpha=0.45, solid_capstyle="round")
    ax.plot(x[:, 0], y[:, 0], "-", color="crimson", lw=1.2, label="head", zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(
        "Head trajectory through the walls; grey: body every "
        f"{(result['time'][-1] - result['time'][0]) / max(snapshots - 1, 1):.3g} s"
    )
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    if with_offset:
        assert layout.midline is not None
        along, offset = stations(np.column_stack((x[:, 0], y[:, 0])), layout.midline)
        half = half_width(layout)
        below = fig.add_subplot(grid[1])
        below.plot(along, offset, "-", color="crimson", lw=0.8, label="head")
        for side in (half, -half):
            below.axhline(side, color="0.1", lw=2)
        below.axhline(0.0, color="0.6", ls="--", lw=0.8)
        below.set_ylim(-1.15 * half, 1.15 * half)
        below.set_xlabel("distance along the midline (m)")
        below.set_ylabel("offset (m), > 0: left")
        below.set_title("Head's offset from the midline; black: the walls of the passage")
        below.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_sensor_readings(result: np.ndarray, roles: Roles, path: str | Path) -> Path:
    """Every sensor pair's left and right distance against time (Fig. 16)."""
    if roles.sensors is None:
        raise SimuunError(f"the system has no distance sensors to draw (roles: {roles})")
    pairs = range(1, roles.pairs + 1)
    fig, axes = new_figure(rows=len(pairs), size=(8, 1.8 + 1.6 * len(pairs)))
    t = result["time"]
    for ax, j in zip(axes, pairs):
        ax.plot(t, result[f"{roles.sensors}.sensor[{j}].left"], lw=0.8, label=f"d_L,{j}")
        ax.plot(t, result[f"{roles.sensors}.sensor[{j}].right"], lw=0.8, label=f"d_R,{j}")
        ax.set_ylabel(f"pair {j} (m)")
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].set_title("Outputs of the sensing array")
    axes[-1].set_xlabel("time (s)")
    return save_figure(fig, path)


def plot_control(result: np.ndarray, roles: Roles, path: str | Path) -> Path:
    """The shape control under the controller (Fig. 17): the motoneuron outputs of the
    first and last CPG segments and the tonic inputs I_L, I_R; or, for the explicit gait,
    the joint angles and the offset psi."""
    if roles.controller is None:
        raise SimuunError(f"the system has no controller to draw (roles: {roles})")
    fig, (top, bottom) = new_figure(rows=2, size=(8, 6))
    t = result["time"]
    if roles.cpg is not None:
        for k, style in ((1, "-"), (roles.segments, ":")):
            for side, colour in (("left", "tab:blue"), ("right", "tab:orange")):
                top.plot(
                    t,
                    result[f"{roles.cpg}.segment[{k}].{side}"],
                    style,
                    lw=0.8,
                    color=colour,
                    label=f"segment {k} {side}",
                )
        top.set_ylabel("motoneuron output")
        top.set_title(f"Motoneuron outputs of the first and last of {roles.segments} CPG segments")
        top.legend(loc="upper right", fontsize=7, ncol=2)
        for side, label in (("tonic_left", "I_L"), ("tonic_right", "I_R")):
            bottom.plot(t, result[f"{roles.controller}.{side}"], lw=1, label=label)
        bottom.set_ylabel("tonic input")
    else:
        for j in range(1, roles.links):
            top.plot(t, np.degrees(result[f"{roles.body}.joint[{j}].angle"]), lw=0.6)
        top.set_ylabel("joint angle (deg)")
        top.set_title("Joint angles of the explicit gait")
        bottom.plot(t, np.degrees(result[f"{roles.controller}.offset"]), lw=1, label="psi")
        bottom.set_ylabel("offset (deg)")
    bottom.legend(loc="upper right", fontsize=8)
    bottom.set_xlabel("time (s)")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


_LEGEND_LINES = 12  # a panel with more lines names them in its title only


def plot_columns(
    result: np.ndarray, names: list[str], path: str | Path, metadata: dict[str, dict[str, str]] | None = None
) -> Path:
    """Columns ``names`` of any result against time, one panel per unit, as PNG (or SVG...).

    ``metadata`` gives each column's ``unit`` and ``description``
    (:func:`orchestrator.results.read_metadata`): columns of one unit share a panel whose
    axis says the unit, and few lines are labelled with their descriptions too.
    """
    if not names:
        raise SimuunError("no columns to plot")
    metadata = metadata or {}
    panels: dict[str, list[str]] = {}
    for name in names:
        panels.setdefault(metadata.get(name, {}).get("unit", ""), []).append(name)
    fig, axes = new_figure(rows=len(panels), size=(8, 1.2 + 2.4 * len(panels)))
    t = result["time"]
    for ax, (unit, columns) in zip(axes, panels.items()):
        for name in columns:
            description = metadata.get(name, {}).get("description", "")
            label = f"{name}: {description}" if description and len(columns) <= 3 else name
            ax.plot(t, result[name], lw=0.9, label=label)
        ax.set_ylabel(f"({unit})" if unit and unit != "1" else "(no unit)" if unit == "1" else "(unit not known)")
        if len(columns) <= _LEGEND_LINES:
            ax.legend(loc="best", fontsize=7)
        else:
            ax.set_title(f"{len(columns)} columns: {columns[0]} ... {columns[-1]}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    return save_figure(fig, path)


def passage_files(prefix: str | Path) -> dict[str, Path]:
    """The files of Figs. 15-17 for ``prefix``: ``PREFIX_path.png``, ``_sensors``, ``_control``."""
    prefix = Path(prefix)
    return {kind: prefix.with_name(f"{prefix.name}_{kind}.png") for kind in ("path", "sensors", "control")}


def draw_passage(result: np.ndarray, system: System, roles: Roles, prefix: str | Path) -> dict[str, Path]:
    """Figs. 15-17 of a run between walls (the layout the sensors saw), as
    :func:`passage_files` names them; the control figure when a controller steered."""
    from .centering import layout_of

    layout = layout_of(str(system.get(f"{roles.sensors}.walls")))  # layout_of reads its str
    files = passage_files(prefix)
    drawn = {
        "path": plot_passage(result, roles, layout, files["path"]),
        "sensors": plot_sensor_readings(result, roles, files["sensors"]),
    }
    if roles.controller is not None:
        drawn["control"] = plot_control(result, roles, files["control"])
    return drawn

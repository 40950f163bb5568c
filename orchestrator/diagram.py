"""Pictures of a system's wiring, drawn like a Simulink block diagram.

:func:`draw_system` draws the components as blocks (name, model identifier, number of
inputs and outputs), left to right in dependency order, and the connections as wires
between them, with buses collapsed by :func:`collapse_buses`. Only matplotlib is used
(its Agg and SVG renderers, no pyplot state, no graphviz).

How connections are collapsed into buses (one wire per ordered pair of components):

* Every connection from component A to component B rides on the one wire ``A -> B``.
* Its label has one line per group of signals. Connections whose variable names differ
  only in their ``[index]`` parts form a family; an index that varies within the family
  is written ``[*]``, one that is the same in all of them keeps its number.
* Families that share the part of the name before the last ``.`` (at both ends) merge
  into one line, the last parts listed in braces in connection order:
  ``link[*].{theta,vx,vy,omega}``.
* When every connection of a line joins equally named variables, the names are given
  once (``link[*].{fx,fy,torque} (21)``); otherwise as ``source -> target``
  (``joint[*].{angle,rate,acceleration} -> joint[*].{angle_ref,rate_ref,acceleration_ref} (18)``).
* ``(n)`` closes a line that stands for n > 1 scalar connections; a single connection
  keeps its exact names and has no count (``com_x -> x``).

In the picture ``->`` is drawn as an arrow, long lines are wrapped, buses (wires of more
than one connection) are drawn thick, each wire has its own colour, and wires that run
against the left-to-right order (feedback, e.g. drag -> body) leave the right side of
their source, run below the blocks and come back into the left side of their target,
like a Simulink feedback line. Wires that skip a column run above the blocks.
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from matplotlib.textpath import TextToPath  # imported where it is used: matplotlib is slow to import

from .errors import SimuunError, SystemDescriptionError
from .system import Connection, System

__all__ = ["Bus", "collapse_buses", "draw_system"]

_INDEX_SPLIT = re.compile(r"\[(\d+)\]")


# -- buses ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Bus:
    """All the connections from one component to another, drawn as one wire."""

    source: str
    target: str
    connections: tuple[Connection, ...]
    lines: tuple[str, ...]  # the label, one line per group of signals (see the module doc)

    @property
    def count(self) -> int:
        """Number of scalar connections on the wire."""
        return len(self.connections)

    @property
    def label(self) -> str:
        """The label on one line: the groups joined by ``'; '``."""
        return "; ".join(self.lines)

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}: {self.label}"


@dataclass
class _Family:
    source: str  # pattern, [*] where the index varies
    target: str
    count: int
    same: bool  # every connection joins equally named variables


def _family_key(name: str) -> str:
    return _INDEX_SPLIT.sub("[*]", name)


def _pattern(names: list[str]) -> str:
    """The common form of names that differ only in their indices."""
    if len(set(names)) == 1:
        return names[0]
    parts = [_INDEX_SPLIT.split(n) for n in names]  # text, index, text, index, ..., text
    out = []
    for i, piece in enumerate(parts[0]):
        if i % 2 == 0:
            out.append(piece)
        else:
            out.append(f"[{piece}]" if len({p[i] for p in parts}) == 1 else "[*]")
    return "".join(out)


def _label_lines(connections: list[Connection]) -> tuple[str, ...]:
    families: dict[tuple[str, str], list[Connection]] = {}
    for c in connections:
        families.setdefault((_family_key(c.source_var), _family_key(c.target_var)), []).append(c)
    fams = [
        _Family(
            _pattern([c.source_var for c in cs]),
            _pattern([c.target_var for c in cs]),
            len(cs),
            all(c.source_var == c.target_var for c in cs),
        )
        for cs in families.values()
    ]
    groups: dict[object, list[_Family]] = {}
    for i, f in enumerate(fams):
        s_head, _, _ = f.source.rpartition(".")
        t_head, _, _ = f.target.rpartition(".")
        key = (s_head, t_head, f.same) if s_head and t_head else i  # names without a '.': alone
        groups.setdefault(key, []).append(f)
    lines = []
    for group in groups.values():
        if len(group) == 1:
            f = group[0]
            text = f.source if f.same else f"{f.source} -> {f.target}"
        else:
            s_head = group[0].source.rpartition(".")[0]
            t_head = group[0].target.rpartition(".")[0]
            s_leaves = ",".join(f.source.rpartition(".")[2] for f in group)
            t_leaves = ",".join(f.target.rpartition(".")[2] for f in group)
            text = f"{s_head}.{{{s_leaves}}}"
            if not group[0].same:
                text += f" -> {t_head}.{{{t_leaves}}}"
        n = sum(f.count for f in group)
        lines.append(text + (f" ({n})" if n > 1 else ""))
    return tuple(lines)


def collapse_buses(system: System) -> list[Bus]:
    """Group the system's scalar connections into one bus per (source, target) pair.

    Buses come in the order of their first connection; the label rules are in the
    module documentation.
    """
    pairs: dict[tuple[str, str], list[Connection]] = {}
    for c in system.connections:
        pairs.setdefault((c.source, c.target), []).append(c)
    return [Bus(s, t, tuple(cs), _label_lines(cs)) for (s, t), cs in pairs.items()]


# -- layout -----------------------------------------------------------------------------
# All lengths in inches: the axes fill the figure, one data unit is one inch.
_FONT = "DejaVu Sans"
_LABEL_SIZE = 8.0
_LINE = 1.25  # line spacing, in font sizes
_PAD = 0.06
_STUB = 0.16  # spacing of the vertical runs beside a column
_MIN_SLOT = 0.30  # vertical room per port
_BLOCK_VGAP = 0.55  # between blocks stacked in a column
_MIN_ZONE = 0.55  # least horizontal room for a wire between columns
_LANE_GAP = 0.14
_MARGIN = 0.25
_WRAP = 56  # characters per label line in the picture
_MAX_LINES = 8  # label lines shown per wire
_COLOURS = [
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#7f7f7f",
    "#bcbd22",
]

_measurer: TextToPath | None = None


def _text_width(
    text: str, size: float, weight: str = "normal", style: Literal["normal", "italic", "oblique"] = "normal"
) -> float:
    global _measurer
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextToPath

    if _measurer is None:
        _measurer = TextToPath()
    prop = FontProperties(family=_FONT, size=size, weight=weight, style=style)
    return max(_measurer.get_text_width_height_descent(line, prop, ismath=False)[0] for line in text.split("\n")) / 72.0


def _text_height(n_lines: int, size: float) -> float:
    return n_lines * size * _LINE / 72.0


def _wrap(line: str, width: int = _WRAP) -> list[str]:
    if len(line) <= width:
        return [line]
    if " \u2192 " in line:
        head, tail = line.split(" \u2192 ", 1)
        return _wrap(head, width) + _wrap("\u2192 " + tail, width)
    out, current = [], ""
    for token in re.split(r"(?<=,)", line):  # break after commas
        if current.strip() and len(current) + len(token) > width:
            out.append(current)
            current = "    " + token
        else:
            current += token
    out.append(current)
    return out


def _display_label(bus: Bus) -> str:
    shown: list[str] = []
    for i, line in enumerate(bus.lines):
        wrapped = _wrap(line.replace(" -> ", " \u2192 "))
        if len(shown) + len(wrapped) > _MAX_LINES - (1 if i < len(bus.lines) - 1 else 0):
            rest = len(bus.lines) - i
            shown.append(f"\u2026 and {rest} more signal group{'s' if rest > 1 else ''}")
            break
        shown.extend(wrapped)
    return "\n".join(shown)


@dataclass
class _Edge:
    bus: Bus
    colour: str
    kind: str = "direct"  # direct (next column), over (skips columns), under (feedback)
    lane: int = 0
    text: str = ""
    text_w: float = 0.0
    text_h: float = 0.0
    y_out: float = 0.0  # port heights, relative to the block centre until placed
    y_in: float = 0.0
    x_out: float = 0.0  # vertical run beside the source (over, under) ...
    x_in: float = 0.0  # ... and beside the target (over, under, bent direct)
    lane_y: float = 0.0
    zone: tuple[float, float] = (0.0, 0.0)


@dataclass
class _Block:
    name: str
    texts: tuple[str, str, str]
    column: int = 0
    row: int = 0
    width: float = 0.0
    height: float = 0.0
    x: float = 0.0  # centre
    y: float = 0.0
    left: list[_Edge] = field(default_factory=list)  # incoming, top to bottom
    right: list[_Edge] = field(default_factory=list)  # outgoing, top to bottom

    @property
    def top(self) -> float:
        return self.y + self.height / 2

    @property
    def bottom(self) -> float:
        return self.y - self.height / 2


def _order(names: list[str], buses: list[Bus]) -> list[str]:
    """A left-to-right order with few wires going back (Eades-Lin-Smyth heuristic)."""
    rank = {n: i for i, n in enumerate(names)}
    succ: dict[str, dict[str, int]] = defaultdict(dict)
    pred: dict[str, dict[str, int]] = defaultdict(dict)
    for b in buses:
        if b.source != b.target:
            succ[b.source][b.target] = b.count
            pred[b.target][b.source] = b.count
    remaining = list(names)
    left: list[str] = []
    right: list[str] = []
    while remaining:
        changed = True
        while changed:
            changed = False
            for n in list(remaining):
                if not (succ[n].keys() & set(remaining)) and (pred[n].keys() & set(remaining)):  # a sink
                    right.insert(0, n)
                    remaining.remove(n)
                    changed = True
            for n in list(remaining):
                if not (pred[n].keys() & set(remaining)):  # a source (or unconnected)
                    left.append(n)
                    remaining.remove(n)
                    changed = True
        if remaining:  # every one left is on a cycle: break it where it costs least
            live, placed = set(remaining), set(left)

            def merit(m: str, live: set[str] = live, placed: set[str] = placed) -> tuple[int, bool, int, int]:
                out_live = [t for t in succ[m] if t in live]
                in_live = [t for t in pred[m] if t in live]
                return (
                    len(out_live) - len(in_live),  # fewest wires sent back
                    any(p in placed for p in pred[m]),  # fed by what is placed
                    sum(succ[m][t] for t in out_live) - sum(pred[m][t] for t in in_live),
                    -rank[m],
                )

            n = max(remaining, key=merit)
            left.append(n)
            remaining.remove(n)
    return left + right


def _layout(system: System, buses: list[Bus]) -> tuple[dict[str, _Block], list[_Edge], list[list[str]]]:
    names = list(system.components)
    order = _order(names, buses)
    pos = {n: i for i, n in enumerate(order)}
    edges = [_Edge(b, _COLOURS[i % len(_COLOURS)]) for i, b in enumerate(buses)]

    # columns: longest path over the forward wires
    layer = {n: 0 for n in names}
    for n in order:
        for e in edges:
            if e.bus.target == n and pos[e.bus.source] < pos[n]:
                layer[n] = max(layer[n], layer[e.bus.source] + 1)
    n_cols = max(layer.values()) + 1
    columns: list[list[str]] = [[] for _ in range(n_cols)]
    for n in order:
        columns[layer[n]].append(n)
    for e in edges:
        s, t = layer[e.bus.source], layer[e.bus.target]
        e.kind = (
            "direct" if t == s + 1 and pos[e.bus.source] < pos[e.bus.target] else ("over" if t > s + 1 else "under")
        )

    # rows: barycentres of the neighbours in the previous column, then the next
    def sweep(cols: list[list[str]], neighbours_of: Callable[[str], list[str]]) -> None:
        for c in range(1, len(cols)):
            row = {n: i for i, n in enumerate(cols[c - 1])}
            here = {n: i for i, n in enumerate(cols[c])}

            def centre(n: str, row: dict[str, int] = row, here: dict[str, int] = here) -> tuple[float, int]:
                near = [row[m] for m in neighbours_of(n) if m in row]
                return ((sum(near) / len(near)) if near else here[n], here[n])

            cols[c].sort(key=centre)

    sweep(columns, lambda n: [e.bus.source for e in edges if e.bus.target == n and e.kind == "direct"])
    backwards = columns[::-1]
    sweep(backwards, lambda n: [e.bus.target for e in edges if e.bus.source == n and e.kind == "direct"])
    columns = backwards[::-1]

    blocks: dict[str, _Block] = {}
    for c, col in enumerate(columns):
        for r, n in enumerate(col):
            model = system.components[n].model
            n_in = sum(v.causality == "input" for v in model.variables.values())
            n_out = sum(v.causality == "output" for v in model.variables.values())
            io = f"{n_in} input{'s' if n_in != 1 else ''} \u00b7 {n_out} output{'s' if n_out != 1 else ''}"
            blocks[n] = _Block(n, (n, model.model_identifier, io), c, r)

    # lanes: the shorter a wire's span, the nearer its lane runs to the blocks
    for kind in ("over", "under"):
        mine = [e for e in edges if e.kind == kind]
        mine.sort(key=lambda e: (abs(layer[e.bus.target] - layer[e.bus.source]), pos[e.bus.source]))
        for i, e in enumerate(mine):
            e.lane = i

    for e in edges:
        e.text = _display_label(e.bus)
        e.text_w = _text_width(e.text, _LABEL_SIZE)
        e.text_h = _text_height(e.text.count("\n") + 1, _LABEL_SIZE)

    # ports: over wires at the top of a side, feedback at the bottom, so that they nest
    def side_key(e: _Edge, other: str) -> tuple[int, float]:
        if e.kind == "over":
            return (0, -e.lane)
        if e.kind == "under":
            return (2, -e.lane)
        return (1, blocks[other].row)

    for e in edges:
        blocks[e.bus.source].right.append(e)
        blocks[e.bus.target].left.append(e)
    for b in blocks.values():
        b.right.sort(key=lambda e: side_key(e, e.bus.target))
        b.left.sort(key=lambda e: side_key(e, e.bus.source))

    # block sizes and port heights (relative to the block centre)
    name_size, small = 11.0, 8.0
    for b in blocks.values():
        b.width = max(
            1.35,
            max(
                _text_width(b.texts[0], name_size, weight="bold"),
                _text_width(b.texts[1], small, style="italic"),
                _text_width(b.texts[2], small),
            )
            + 0.4,
        )
        content = _text_height(1, name_size) + 2 * _text_height(1, small) + 0.32
        right_slots: list[float] = [
            max(_MIN_SLOT, 2 * e.text_h + 4 * _PAD) if e.kind == "direct" else _MIN_SLOT for e in b.right
        ]
        left_slots: list[float] = [_MIN_SLOT for _ in b.left]
        b.height = max(content, sum(right_slots), sum(left_slots))
        for slots, side, attr in ((right_slots, b.right, "y_out"), (left_slots, b.left, "y_in")):
            if not slots:
                continue
            extra = (b.height - sum(slots)) / len(slots)
            top = b.height / 2
            for slot, e in zip(slots, side):
                h = slot + extra
                setattr(e, attr, top - h / 2)
                top -= h

    # heights: stack each column, centre it, then shift columns to straighten wires
    for col in columns:
        total = sum(blocks[n].height for n in col) + _BLOCK_VGAP * (len(col) - 1)
        top = total / 2
        for n in col:
            blocks[n].y = top - blocks[n].height / 2
            top -= blocks[n].height + _BLOCK_VGAP

    def shift_column(c: int, dy: float) -> None:
        for n in columns[c]:
            blocks[n].y += dy

    for c in range(n_cols):
        incoming = [
            blocks[e.bus.source].y + e.y_out - (blocks[e.bus.target].y + e.y_in)
            for e in edges
            if e.kind == "direct" and layer[e.bus.target] == c
        ]
        outgoing = [
            blocks[e.bus.target].y + e.y_in - (blocks[e.bus.source].y + e.y_out)
            for e in edges
            if e.kind == "direct" and layer[e.bus.source] == c
        ]
        deltas = sorted(incoming or outgoing)
        if deltas:
            shift_column(c, deltas[len(deltas) // 2])
    for e in edges:  # absolute port heights from here on
        e.y_out += blocks[e.bus.source].y
        e.y_in += blocks[e.bus.target].y

    # vertical runs beside each column: out of its right side, into its left side
    outs: list[list[_Edge]] = [[] for _ in range(n_cols)]
    ins: list[list[_Edge]] = [[] for _ in range(n_cols)]
    bends: list[list[_Edge]] = [[] for _ in range(n_cols)]
    for e in edges:
        if e.kind == "direct":
            if abs(e.y_out - e.y_in) > 1e-6:
                bends[layer[e.bus.target]].append(e)
        else:
            outs[layer[e.bus.source]].append(e)
            ins[layer[e.bus.target]].append(e)

    def run_order(es: list[_Edge]) -> list[_Edge]:  # nearest the column first
        return sorted((e for e in es if e.kind == "over"), key=lambda e: -e.lane) + sorted(
            (e for e in es if e.kind == "under"), key=lambda e: e.lane
        )

    for c in range(n_cols):
        outs[c] = run_order(outs[c])
        ins[c] = run_order(ins[c])
        bends[c].sort(key=lambda e: (e.y_in > e.y_out, e.y_out if e.y_in > e.y_out else -e.y_out))

    col_w = [max(blocks[n].width for n in col) for col in columns]
    x = _MARGIN + (len(ins[0]) + len(bends[0]) + 1) * _STUB
    for c in range(n_cols):
        left, right = x, x + col_w[c]
        for n in columns[c]:
            blocks[n].x = (left + right) / 2
        for i, e in enumerate(ins[c]):
            e.x_in = left - _STUB * (i + 1)
        for i, e in enumerate(bends[c]):
            e.x_in = left - _STUB * (len(ins[c]) + i + 1)
        for i, e in enumerate(outs[c]):
            e.x_out = right + _STUB * (i + 1)
        # the gap to the next column: runs out of this one, labels, runs into the next
        x = right + _STUB * len(outs[c]) + _PAD
        if c + 1 < n_cols:
            direct = [e for e in edges if e.kind == "direct" and layer[e.bus.source] == c]
            zone = max([_MIN_ZONE] + [e.text_w + 2 * _PAD for e in direct])
            for e in direct:
                e.zone = (x, x + zone)
            x += zone + _PAD + _STUB * (len(ins[c + 1]) + len(bends[c + 1]) + 1)
    # lanes above (wires skipping columns) and below (feedback)
    top = max(b.top for b in blocks.values())
    bottom = min(b.bottom for b in blocks.values())
    y = top + _LANE_GAP
    for e in sorted((e for e in edges if e.kind == "over"), key=lambda e: e.lane):
        y += _LANE_GAP
        e.lane_y = y
        y += e.text_h + 2 * _PAD
    y = bottom - _LANE_GAP
    for e in sorted((e for e in edges if e.kind == "under"), key=lambda e: e.lane):
        y -= e.text_h + 2 * _PAD + _LANE_GAP
        e.lane_y = y
    return blocks, edges, columns


# -- drawing ----------------------------------------------------------------------------
def _route(e: _Edge, blocks: dict[str, _Block]) -> list[tuple[float, float]]:
    src, dst = blocks[e.bus.source], blocks[e.bus.target]
    start = (src.x + src.width / 2, e.y_out)
    end = (dst.x - dst.width / 2, e.y_in)
    if e.kind == "direct":
        if abs(e.y_out - e.y_in) <= 1e-6:
            return [start, end]
        return [start, (e.x_in, e.y_out), (e.x_in, e.y_in), end]
    return [start, (e.x_out, e.y_out), (e.x_out, e.lane_y), (e.x_in, e.lane_y), (e.x_in, e.y_in), end]


def _label_anchor(e: _Edge) -> tuple[float, float]:
    """Bottom centre of a wire's label: above its first run between columns, or its lane."""
    if e.kind == "direct":
        return (e.zone[0] + e.zone[1]) / 2, e.y_out + _PAD
    return (e.x_out + e.x_in) / 2, e.lane_y + _PAD


def _label_box(e: _Edge) -> tuple[float, float, float, float]:
    x, y = _label_anchor(e)
    return (x - e.text_w / 2 - _PAD, y - _PAD / 2, x + e.text_w / 2 + _PAD, y + e.text_h + _PAD)


def draw_system(system: System, path: str | Path, title: str | None = None) -> Path:
    """Draw the system's wiring to ``path`` (.png or .svg, by its suffix); returns the path.

    Components are blocks left to right in dependency order, connections are wires with
    buses collapsed (:func:`collapse_buses`); feedback wires run back below the blocks.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".png", ".svg"):
        raise SimuunError(f"{path}: unsupported picture format '{path.suffix}'; use .png or .svg")
    if not system.components:
        raise SystemDescriptionError(f"system '{system.name}' has no components to draw")

    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch
    from matplotlib.path import Path as MplPath

    buses = collapse_buses(system)
    blocks, edges, _ = _layout(system, buses)

    # what is drawn, as (x0, y0, x1, y1), to size the figure
    boxes = [(b.x - b.width / 2, b.bottom, b.x + b.width / 2, b.top) for b in blocks.values()]
    for e in edges:
        boxes.append(_label_box(e))
        for px, py in _route(e, blocks):
            boxes.append((px, py, px, py))
    x0 = min(b[0] for b in boxes) - _MARGIN
    x1 = max(b[2] for b in boxes) + _MARGIN
    heading = title if title is not None else f"{system.name}"
    n_conn = len(system.connections)
    caption = f"{len(blocks)} component{'s' if len(blocks) != 1 else ''}, " + (
        f"{n_conn} scalar connection{'s' if n_conn != 1 else ''} in {len(edges)} wire{'s' if len(edges) != 1 else ''}."
        if n_conn
        else "no connections."
    )
    if any(e.bus.count > 1 for e in edges):
        caption += " Thick wire: a bus; (n): its number of scalar signals"
        caption += "; [*]: every index." if any("[*]" in e.bus.label for e in edges) else "."
    cap_size, title_size = 7.5, 13.0
    y1 = max(b[3] for b in boxes) + _MARGIN + (_text_height(1, title_size) + 0.1 if heading else 0)
    y0 = min(b[1] for b in boxes) - _MARGIN - _text_height(1, cap_size) - 0.05
    width = max(
        x1 - x0,
        _text_width(heading, title_size, weight="bold") + 2 * _MARGIN,
        _text_width(caption, cap_size) + 2 * _MARGIN,
    )
    extra = width - (x1 - x0)
    x0, x1 = x0 - extra / 2, x1 + extra / 2
    height = y1 - y0

    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "simuun", "font.family": _FONT}):
        fig = Figure(figsize=(width, height))
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_axis_off()
        fig.patch.set_facecolor("white")

        for e in edges:
            bus = e.bus.count > 1
            ax.add_patch(
                FancyArrowPatch(
                    path=MplPath(_route(e, blocks)),
                    arrowstyle="-|>",
                    mutation_scale=14 if bus else 11,
                    lw=2.4 if bus else 1.2,
                    color=e.colour,
                    joinstyle="miter",
                    capstyle="butt",
                    zorder=2,
                )
            )
        for e in edges:
            lx, ly = _label_anchor(e)
            ax.text(
                lx,
                ly,
                e.text,
                ha="center",
                va="bottom",
                fontsize=_LABEL_SIZE,
                color=e.colour,
                linespacing=_LINE,
                parse_math=False,
                zorder=4,
                bbox=dict(boxstyle="round,pad=0.18", fc="white", ec="none", alpha=0.9),
            )
        for b in blocks.values():
            ax.add_patch(
                FancyBboxPatch(
                    (b.x - b.width / 2, b.bottom),
                    b.width,
                    b.height,
                    boxstyle="round,pad=0,rounding_size=0.07",
                    fc="#eaf1fb",
                    ec="#2b4c7e",
                    lw=1.5,
                    zorder=3,
                )
            )
            h_name, h_small = _text_height(1, 11.0), _text_height(1, 8.0)
            y = b.y + (h_name + 2 * h_small) / 2
            ax.text(
                b.x,
                y,
                b.texts[0],
                ha="center",
                va="top",
                fontsize=11.0,
                weight="bold",
                color="#12233f",
                parse_math=False,
                zorder=5,
            )
            y -= h_name
            ax.text(
                b.x,
                y,
                b.texts[1],
                ha="center",
                va="top",
                fontsize=8.0,
                style="italic",
                color="#4a5a70",
                parse_math=False,
                zorder=5,
            )
            y -= h_small
            ax.text(
                b.x, y, b.texts[2], ha="center", va="top", fontsize=8.0, color="#26364f", parse_math=False, zorder=5
            )
        if heading:
            ax.text(
                (x0 + x1) / 2,
                y1 - 0.12,
                heading,
                ha="center",
                va="top",
                fontsize=title_size,
                weight="bold",
                color="#12233f",
                parse_math=False,
            )
        ax.text(
            (x0 + x1) / 2,
            y0 + 0.1,
            caption,
            ha="center",
            va="bottom",
            fontsize=cap_size,
            color="#666666",
            parse_math=False,
        )

        dpi = max(60.0, min(150.0, 6000.0 / max(width, height)))
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(
                path,
                format=suffix[1:],
                dpi=dpi,
                facecolor="white",
                metadata={"Date": None} if suffix == ".svg" else None,
            )
        except OSError as exc:
            raise SimuunError(f"{path}: cannot write the picture ({exc.strerror or exc})") from None
    return path

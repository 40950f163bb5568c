"""`simuun graph`: buses collapsed into labelled wires, and the wiring drawn as PNG or SVG."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from orchestrator.diagram import Bus, _label_box, _layout, _route, collapse_buses, draw_system
from orchestrator.errors import SimuunError
from orchestrator.model import Model, Variable
from orchestrator.system import System
from simuun.swimmers import Swimmer

SWIMMER_BUSES = [
    (
        "gait",
        "body",
        18,
        ("joint[*].{angle,rate,acceleration} -> joint[*].{angle_ref,rate_ref,acceleration_ref} (18)",),
    ),
    ("body", "drag", 28, ("link[*].{theta,vx,vy,omega} (28)",)),
    ("drag", "body", 21, ("link[*].{fx,fy,torque} (21)",)),
]


@pytest.fixture(scope="module")
def swimmer(fmu_dir) -> System:
    return Swimmer(coupling="separate").system(fmu_dir)  # three components


def model(ident: str, inputs=(), outputs=()) -> Model:
    """An FMU interface without an FMU: enough to wire and draw."""
    variables = {n: Variable(n, i, "Real", "input", "continuous", 0.0) for i, n in enumerate(inputs)}
    variables |= {n: Variable(n, 1000 + i, "Real", "output", "continuous") for i, n in enumerate(outputs)}
    return Model(Path(f"{ident}.fmu"), ident, "{guid}", variables, {o: () for o in outputs})


def links(n, *quantities):
    return [f"link[{i}].{q}" for i in range(1, n + 1) for q in quantities]


def summary(buses: list[Bus]):
    return [(b.source, b.target, b.count, b.lines) for b in buses]


# -- collapsing ---------------------------------------------------------------------------
def test_swimmer_collapses_to_three_buses(swimmer):
    buses = collapse_buses(swimmer)
    assert summary(buses) == SWIMMER_BUSES
    assert [c for b in buses for c in b.connections] == swimmer.connections  # all, once, in order
    assert str(buses[1]) == "body -> drag: link[*].{theta,vx,vy,omega} (28)"
    assert buses[2].label == "link[*].{fx,fy,torque} (21)"


def test_single_connection_keeps_its_exact_names():
    s = System("one")
    s.add_component("a", model("A", outputs=["com_x", "link[3].vx"]))
    s.add_component("b", model("B", inputs=["x", "link[3].vx"]))
    s.connect("a.com_x", "b.x")
    assert summary(collapse_buses(s)) == [("a", "b", 1, ("com_x -> x",))]
    s.connect("a.link[3].vx", "b.link[3].vx")  # an index with nothing to collapse stays as it is
    assert summary(collapse_buses(s)) == [("a", "b", 2, ("com_x -> x", "link[3].vx"))]


def test_labelling_rules():
    s = System("rules")
    s.add_component("body", model("Body", outputs=links(3, "x", "y", "theta") + ["com_x", "I_L", "I_R"]))
    s.add_component(
        "sens",
        model(
            "Sensors",
            inputs=["head.x", "head.y", "head.theta", "tail.x"]
            + [f"x[{i}]" for i in (1, 2, 3)]
            + ["drive_left", "drive_right"],
        ),
    )
    s.add_component("drag", model("Drag", inputs=links(3, "x")))
    s.connect("body.link[1].x", "sens.head.x")  # a fixed index keeps its number ...
    s.connect("body.link[1].y", "sens.head.y")  # ... and shared heads merge in braces
    s.connect("body.link[1].theta", "sens.head.theta")
    s.connect("body.link[3].x", "sens.tail.x")
    for i in (1, 2, 3):  # one output fanned out to an array
        s.connect("body.com_x", f"sens.x[{i}]")
    s.connect("body.I_L", "sens.drive_left")  # names without a '.' stay on their own
    s.connect("body.I_R", "sens.drive_right")
    s.connect("body.link[1].x", "drag.link[2].x")  # shifted indices are no "same name" bus
    s.connect("body.link[2].x", "drag.link[3].x")
    assert summary(collapse_buses(s)) == [
        (
            "body",
            "sens",
            9,
            (
                "link[1].{x,y,theta} -> head.{x,y,theta} (3)",
                "link[3].x -> tail.x",
                "com_x -> x[*] (3)",
                "I_L -> drive_left",
                "I_R -> drive_right",
            ),
        ),
        ("body", "drag", 2, ("link[*].x -> link[*].x (2)",)),
    ]


# -- layout ---------------------------------------------------------------------------------
def test_swimmer_layout_sources_first_feedback_below(swimmer):
    blocks, edges, columns = _layout(swimmer, collapse_buses(swimmer))
    assert columns == [["gait"], ["body"], ["drag"]]
    kinds = {(e.bus.source, e.bus.target): e.kind for e in edges}
    assert kinds == {("gait", "body"): "direct", ("body", "drag"): "direct", ("drag", "body"): "under"}
    feedback = next(e for e in edges if e.kind == "under")
    assert feedback.lane_y < min(b.bottom for b in blocks.values())  # runs back below the blocks
    _assert_clean(blocks, edges)


def _overlaps(a, b, eps=1e-6):
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def _assert_clean(blocks, edges):
    """No block on another, no wire through a block, no label on a block."""
    rects = {n: (b.x - b.width / 2, b.bottom, b.x + b.width / 2, b.top) for n, b in blocks.items()}
    names = list(rects)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert not _overlaps(rects[a], rects[b]), f"blocks {a} and {b} overlap"
    for e in edges:
        route = _route(e, blocks)
        assert all(p == q or p[0] == q[0] or p[1] == q[1] for p, q in zip(route, route[1:])), "not orthogonal"
        for (x0, y0), (x1, y1) in zip(route, route[1:]):
            seg = (min(x0, x1), min(y0, y1), max(x0, x1), max(y0, y1))
            for n, r in rects.items():  # the open rectangle, so wires may end on its edge
                inside = seg[0] < r[2] - 1e-6 and seg[2] > r[0] + 1e-6 and seg[1] < r[3] - 1e-6 and seg[3] > r[1] + 1e-6
                assert not inside, f"wire {e.bus.source}->{e.bus.target} crosses block {n}"
        for n, r in rects.items():
            assert not _overlaps(_label_box(e), r), f"label of {e.bus.source}->{e.bus.target} covers {n}"


def ring_system(n: int) -> System:
    """n components in a ring with a self-loop, wires skipping columns and going back."""
    s = System("ring")
    names = [f"c{i}" for i in range(1, n + 1)]
    io = [f"u{i}" for i in range(1, 6)] + [f"v[{k}].x" for k in (1, 2, 3)]
    oo = [f"y{i}" for i in range(1, 6)] + [f"w[{k}].x" for k in (1, 2, 3)]
    for name in names:
        s.add_component(name, model("Block" + name.upper(), io, oo))
    for a, b in zip(names, names[1:] + names[:1]):
        if a != b:
            s.connect(f"{a}.y1", f"{b}.u1")
    if n >= 4:
        s.connect(f"{names[0]}.y2", f"{names[3]}.u2")  # skips two columns
        s.connect(f"{names[-1]}.y3", f"{names[1]}.u3")  # a second feedback wire
    s.connect(f"{names[n // 2]}.w[*].x", f"{names[n // 2]}.v[*].x")  # onto itself
    return s


@pytest.mark.parametrize("n", [1, 2, 3, 5, 10])
def test_layout_is_clean_for_any_size(n, tmp_path):
    s = ring_system(n)
    blocks, edges, columns = _layout(s, collapse_buses(s))
    assert sorted(blocks) == sorted(s.components)
    assert sum(len(c) for c in columns) == n
    _assert_clean(blocks, edges)
    out = draw_system(s, tmp_path / "ring.png")
    assert png_size(out)[0] > 0


def test_stacked_columns_and_unconnected_components(tmp_path):
    s = System("tree")
    s.add_component("src", model("Source", outputs=["a", "b", "c"]))
    for f in ("f1", "f2", "f3"):
        s.add_component(f, model("Filter", ["in"], ["out"]))
    s.add_component("sum", model("Sum", ["x1", "x2", "x3"], ["y"]))
    s.add_component("lonely", model("Unused", ["q"], ["r"]))
    for i, f in enumerate(("f1", "f2", "f3"), start=1):
        s.connect(f"src.{'abc'[i - 1]}", f"{f}.in")
        s.connect(f"{f}.out", f"sum.x{i}")
    blocks, edges, columns = _layout(s, collapse_buses(s))
    assert columns[0][0] == "src" and "lonely" in columns[0]
    assert sorted(columns[1]) == ["f1", "f2", "f3"] and columns[2] == ["sum"]
    assert all(e.kind == "direct" for e in edges)
    _assert_clean(blocks, edges)
    draw_system(s, tmp_path / "tree.svg")


# -- pictures -------------------------------------------------------------------------------
def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_png_of_the_swimmer(swimmer, tmp_path):
    out = draw_system(swimmer, tmp_path / "pictures" / "swimmer.png")  # makes the folder
    assert out == tmp_path / "pictures" / "swimmer.png"
    width, height = png_size(out)
    assert 800 <= width <= 6000 and 200 <= height <= 3000 and width > height
    assert out.stat().st_size > 10_000


def svg_texts(path: Path) -> list[str]:
    root = ET.parse(path).getroot()
    return [t.text for t in root.iter("{http://www.w3.org/2000/svg}text") if t.text]


def test_svg_of_the_swimmer_holds_names_and_labels_as_text(swimmer, tmp_path):
    out = draw_system(swimmer, str(tmp_path / "swimmer.SVG"), title="Explicit-gait swimmer")
    texts = svg_texts(out)
    for name in (
        "gait",
        "body",
        "drag",
        "Gait7",
        "BodyChain7Prescribed",
        "DragModel7",
        "Explicit-gait swimmer",
        "link[*].{theta,vx,vy,omega} (28)",
        "link[*].{fx,fy,torque} (21)",
        "joint[*].{angle,rate,acceleration}",
        "\u2192 joint[*].{angle_ref,rate_ref,acceleration_ref} (18)",
    ):
        assert name in texts, name
    assert any("inputs" in t and "outputs" in t for t in texts)
    assert any("67 scalar connections in 3 wires" in t for t in texts)
    assert (
        draw_system(swimmer, tmp_path / "again.svg").read_bytes()
        == draw_system(swimmer, tmp_path / "again2.svg").read_bytes()
    )  # reproducible


def test_long_labels_are_wrapped_and_cut(tmp_path):
    s = System("wide")
    outs = [f"signal_number_{i}_with_a_long_name" for i in range(12)]
    s.add_component("a", model("A", outputs=outs))
    s.add_component("b", model("B", inputs=[f"in_{i}" for i in range(12)]))
    for i, o in enumerate(outs):
        s.connect(f"a.{o}", f"b.in_{i}")
    assert len(collapse_buses(s)[0].lines) == 12
    texts = svg_texts(draw_system(s, tmp_path / "wide.svg"))
    assert any(t.startswith("\u2026 and") and "more signal groups" in t for t in texts)


def test_bad_suffix_and_empty_system(swimmer, tmp_path):
    with pytest.raises(SimuunError, match=r"wiring\.jpg: unsupported picture format '\.jpg'; use \.png or \.svg$"):
        draw_system(swimmer, tmp_path / "wiring.jpg")
    with pytest.raises(SimuunError, match=r"unsupported picture format ''"):
        draw_system(swimmer, tmp_path / "wiring")
    assert not list(tmp_path.iterdir())
    with pytest.raises(SimuunError, match="no components"):
        draw_system(System("empty"), tmp_path / "empty.png")


def test_unwritable_target_is_a_one_line_error(swimmer, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(SimuunError, match="cannot write"):
        draw_system(swimmer, blocker / "x.png")

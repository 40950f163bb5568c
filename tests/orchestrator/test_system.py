"""Building systems: wildcards, and every wiring mistake named in its error."""

from __future__ import annotations

import pytest

from orchestrator.errors import SimuunError
from orchestrator.graph import Batch, Loop, gauss_seidel_order, propagation_schedule
from orchestrator.master import simulate
from orchestrator.settings import MasterSettings
from orchestrator.system import System, parse_boolean
from simuun.build import build_script_fmu

COUNTER = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Integer, Boolean, Real

class Counter(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.enabled = True
        self.count = 0
        self.level = 0.0
        self.register_variable(Boolean("enabled", causality=Fmi2Causality.input))
        self.register_variable(Integer("count", causality=Fmi2Causality.output))
        self.register_variable(Real("level", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        if self.enabled:
            self.count += 1
        self.level = float(self.count)
        return True
"""


@pytest.fixture(scope="module")
def counter_fmu(tmp_path_factory):
    return build_script_fmu(COUNTER, tmp_path_factory.mktemp("counter"))


def swimmer_system(swimmer7) -> System:
    s = System("test")
    s.add_component("gait", swimmer7["gait"])
    s.add_component("body", swimmer7["body_chain"])
    s.add_component("drag", swimmer7["drag_model"])
    return s


def test_bus_wildcards_expand_to_scalar_connections(swimmer7):
    s = swimmer_system(swimmer7)
    made = s.connect("body.link[*].vx", "drag.link[*].vx")
    assert [str(c) for c in made] == [f"body.link[{i}].vx -> drag.link[{i}].vx" for i in range(1, 8)]
    s.connect("gait.joint[*].angle", "body.joint[*].angle_ref")
    assert len(s.connections) == 7 + 6


def test_unknown_variable_is_named_with_a_suggestion(swimmer7):
    s = swimmer_system(swimmer7)
    with pytest.raises(
        SimuunError, match=r"component 'drag'.*no variable 'link\[1\].vz'.*did you mean 'link\[1\].v[xy]'"
    ):
        s.connect("body.link[1].vx", "drag.link[1].vz")
    with pytest.raises(SimuunError, match="no component named 'bodyy'"):
        s.connect("bodyy.link[1].vx", "drag.link[1].vx")
    with pytest.raises(SimuunError, match="no variable 'link\\[9\\].mass'"):
        s.set("body.link[9].mass", 1.0)


def test_an_input_fed_twice_is_refused(swimmer7):
    s = swimmer_system(swimmer7)
    s.connect("body.link[1].vx", "drag.link[1].vx")
    with pytest.raises(
        SimuunError, match=r"input 'drag.link\[1\].vx' is fed twice.*body.link\[1\].vx.*body.link\[1\].vy"
    ):
        s.connect("body.link[1].vy", "drag.link[1].vx")


def test_an_input_fed_twice_is_refused_after_the_connections_were_changed_by_hand(swimmer7):
    s = swimmer_system(swimmer7)
    s.connect("body.link[*].vx", "drag.link[*].vx")
    s.connections[:] = [c for c in s.connections if c.target_var != "link[2].vx"]
    s.connect("body.link[2].vy", "drag.link[2].vx")  # free again
    with pytest.raises(SimuunError, match=r"input 'drag.link\[3\].vx' is fed twice.*body.link\[3\].vx"):
        s.connect("body.link[3].vy", "drag.link[3].vx")


def test_a_reference_resolves_to_its_matches_or_to_one_error(swimmer7):
    s = swimmer_system(swimmer7)
    component, matches = s.resolve("body.link[*].vx")
    assert component.name == "body"
    assert [(var.name, indices) for var, indices in matches] == [(f"link[{i}].vx", (str(i),)) for i in range(1, 8)]
    # one lookup serves connecting, setting and recording: the same message from each
    for use in (
        lambda ref: s.connect(ref, "drag.link[*].vx"),
        lambda ref: s.set(ref, 1.0),
        lambda ref: simulate(s, output=[ref]),
    ):
        with pytest.raises(
            SimuunError,
            match=r"^component 'body' .*no variable 'link\[1\]\.vz'; "
            r"did you mean 'link\[1\]\.v[xy]'\?$",
        ):
            use("body.link[*].vz")
    with pytest.raises(SimuunError, match=r"^'body' is not of the form component\.variable$"):
        s.resolve("body")


@pytest.mark.parametrize(
    "text, expected", [("true", True), ("False", False), ("1", True), ("0", False), (1, True), (0.0, False)]
)
def test_booleans_read_as_xml_schema_writes_them(text, expected):
    assert parse_boolean(text) is expected


def test_one_boolean_parser_for_values_and_settings(swimmer7):
    with pytest.raises(ValueError):
        parse_boolean("yes")
    s = swimmer_system(swimmer7)
    with pytest.raises(SimuunError, match=r"^drag\.distributed: 'yes' is not a valid Boolean$"):
        s.set("drag.distributed", "yes")
    with pytest.raises(SimuunError, match=r"^adaptive must be true or false, got 'yes'$"):
        MasterSettings(adaptive="yes")


def test_direction_and_type_are_checked(swimmer7, counter_fmu):
    s = swimmer_system(swimmer7)
    s.add_component("counter", counter_fmu)
    with pytest.raises(SimuunError, match="is an input, not an output"):
        s.connect("drag.link[1].vx", "body.link[1].fx")
    with pytest.raises(SimuunError, match="is an output, not an input"):
        s.connect("body.link[1].vx", "drag.link[1].fx")
    with pytest.raises(SimuunError, match="type mismatch, Real -> Boolean"):
        s.connect("body.link[1].vx", "counter.enabled")
    with pytest.raises(SimuunError, match="not a valid Real"):
        s.set("drag.lambda_n", "ten")
    with pytest.raises(SimuunError, match="only parameters and inputs can be set"):
        s.set("body.link[1].x", 1.0)


def test_values_are_coerced_to_the_variable_type(swimmer7):
    s = swimmer_system(swimmer7)
    s.set("drag.distributed", "true")
    s.set("body.link[*].mass", "0.2")
    assert s.get("drag.distributed") is True
    assert s.get("body.link[7].mass") == 0.2
    assert s.get("body.link[1].length") == 0.1  # the FMU's own start value


def test_schedule_follows_feedthrough(swimmer7):
    s = swimmer_system(swimmer7)
    for q in ("angle", "rate", "acceleration"):
        s.connect(f"gait.joint[*].{q}", f"body.joint[*].{q}_ref")
    for q in ("theta", "vx", "vy", "omega"):
        s.connect(f"body.link[*].{q}", f"drag.link[*].{q}")
    for q in ("fx", "fy", "torque"):
        s.connect(f"drag.link[*].{q}", f"body.link[*].{q}")
    steps = [(b.component, b.kind) for b in propagation_schedule(s, {"body": {"joint[1].torque"}})]
    # the gait drives the body's kinematics, which drive the drag, whose forces reach the body
    assert steps == [
        ("gait", "get"),
        ("body", "set"),
        ("body", "get"),
        ("drag", "set"),
        ("drag", "get"),
        ("body", "set"),
        ("body", "get"),
    ]
    assert gauss_seidel_order(s) == ["gait", "body", "drag"]


def test_algebraic_loop_is_found_from_the_dependencies(swimmer7):
    """Two drag models feeding each other's inputs through direct feedthrough."""
    s = System("loop")
    s.add_component("a", swimmer7["drag_model"])
    s.add_component("b", swimmer7["drag_model"])
    s.connect("a.link[1].fx", "b.link[1].vx")
    s.connect("b.link[1].fx", "a.link[1].vx")
    s.connect("a.link[2].fy", "b.link[2].vy")  # not part of the loop
    items = propagation_schedule(s, {})
    loops = [i for i in items if isinstance(i, Loop)]
    assert len(loops) == 1
    assert loops[0].components == ["a", "b"]
    assert loops[0].describe() == "a.link[1].fx, b.link[1].fx"
    assert Batch("a", "get", ("link[2].fy",)) in items

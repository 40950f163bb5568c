"""Interoperability: other tools' FMUs in our master, our FMUs and .ssp in fmpy's.

Foreign FMUs are stood in for by FMUs that share no code with ours (``tests/orchestrator/foreign/``):

- C: ``Mass1D`` (force in, position and velocity out, no feedthrough), ``SpringDamper``
  (position and velocity in, force out, all feedthrough) and ``EventCounter`` (Integer,
  Boolean and String variables), written against the FMI 2.0 headers fmpy ships and
  compiled here with fmpy's build helper (CMake), or gcc where CMake is missing;
- stock pythonfmu: ``BouncingBall`` (impacts as events inside ``do_step``; Integer,
  Boolean and String variables) and ``Logic`` (feedthrough of Real, Integer and Boolean
  signals; pythonfmu declares no dependencies, so every output depends on every input).

Each runs alone under ``fmpy.simulate_fmu`` and under our master, with the same outputs;
coupled in our systems they are checked against exact solutions. The other way round,
each of our FMUs runs alone under ``fmpy.simulate_fmu``, and the swimmer ``.ssp`` under
fmpy's ``simulate_ssp``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import fmpy
import numpy as np
import pytest
from conftest import FOREIGN, build_c_fmu
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd
from fmpy.validation import validate_fmu

from orchestrator import MasterSettings, simulate
from orchestrator.errors import SimulationError, SimuunError
from orchestrator.model import Model
from orchestrator.ssp import write_ssp
from orchestrator.system import System
from simuun.build import build_script_fmu
from simuun.swimmers import Swimmer

C_MODELS = {"mass": "Mass1D", "spring_damper": "SpringDamper", "event_counter": "EventCounter"}


# =====================================================================================
# Building the stand-ins
# =====================================================================================


@pytest.fixture(scope="module")
def c_fmus(tmp_path_factory) -> dict[str, Path]:
    dest = tmp_path_factory.mktemp("c_fmus")
    return {name: build_c_fmu(FOREIGN / "c" / name, identifier, dest) for name, identifier in C_MODELS.items()}


@pytest.fixture(scope="module")
def py_fmus(tmp_path_factory) -> dict[str, Path]:
    dest = tmp_path_factory.mktemp("py_fmus")
    return {
        name: build_script_fmu((FOREIGN / "python" / f"{name}.py").read_text(), dest / name)
        for name in ("bouncing_ball", "logic")
    }


# =====================================================================================
# One FMU alone: fmpy.simulate_fmu against our master
# =====================================================================================


def run_ours_alone(
    fmu: Path, values: dict, stop_time: float, step: float, output: list[str] | None = None
) -> np.ndarray:
    """The FMU as the only component of a system, with ``values`` as start values."""
    system = System("alone")
    system.add_component("it", fmu)
    for name, value in values.items():
        system.set(f"it.{name}", value)
    return simulate(
        system,
        MasterSettings(stop_time=stop_time, step=step),
        output=None if output is None else [f"it.{name}" for name in output],
    )


def run_fmpy_alone(
    fmu: Path, values: dict, stop_time: float, step: float, output: list[str] | None = None, validate: bool = True
) -> np.ndarray:
    return fmpy.simulate_fmu(
        str(fmu), start_values=values, stop_time=stop_time, output_interval=step, output=output, validate=validate
    )


def assert_same_outputs(theirs: np.ndarray, ours: np.ndarray, component: str = "it", atol: float = 1e-12) -> list[str]:
    """Every column fmpy recorded is in ours with the same values at the same times."""
    names = [n for n in theirs.dtype.names if n != "time"]
    assert len(names) > 0
    assert len(ours) == len(theirs)
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    for name in names:
        np.testing.assert_allclose(
            ours[f"{component}.{name}"], theirs[name].astype(float), rtol=0, atol=atol, err_msg=name
        )
    return names


def numeric_outputs(fmu: Path) -> list[str]:
    return [v.name for v in Model.load(fmu).variables.values() if v.causality == "output" and v.type != "String"]


# -- the C stand-ins ---------------------------------------------------------------------


def test_c_fmus_are_valid_and_read_as_other_tools_declare_them(c_fmus):
    for path in c_fmus.values():
        assert validate_fmu(str(path)) == [], path.name
    mass, spring, counter = (Model.load(c_fmus[n]) for n in ("mass", "spring_damper", "event_counter"))
    assert mass.generation_tool.startswith("hand-written C")
    assert mass.can_get_set_state and mass.can_variable_step
    # declared feedthrough, not the worst case: the mass's states do not depend on its input
    assert mass.dependencies == {"x": (), "v": (), "a": ("F",)}
    assert spring.dependencies == {"F": ("x", "v"), "P": ("x", "v")}
    assert counter.dependencies["above"] == ("u",) and counter.dependencies["count"] == ()
    # Real and Integer value references overlap (FMI 2.0 numbers them per type)
    assert counter.variables["u"].value_reference == counter.variables["increment"].value_reference == 0
    assert {counter.variables[n].type for n in ("direction", "status")} == {"String"}


C_ALONE = {
    "mass": dict(m=2.0, x0=0.5, v0=-1.0, F=3.0),
    "spring_damper": dict(k=5.0, d=0.3, x=0.2, v=-0.1),
    "event_counter": dict(u=0.7, threshold=0.5, gain=0.5, increment=2, start_count=5, enable=True, direction="down"),
}


@pytest.mark.parametrize("name", C_ALONE)
def test_c_fmu_alone_gives_fmpys_outputs(name, c_fmus):
    fmu, values = c_fmus[name], C_ALONE[name]
    output = numeric_outputs(fmu)
    theirs = run_fmpy_alone(fmu, values, 0.5, 0.01, output)
    ours = run_ours_alone(fmu, values, 0.5, 0.01, output)
    assert set(assert_same_outputs(theirs, ours)) == set(output)
    t = ours["time"]
    if name == "mass":  # a constant force: the exact parabola
        np.testing.assert_allclose(ours["it.x"], 0.5 - t + 0.75 * t**2, atol=1e-12)
        np.testing.assert_allclose(ours["it.a"], 1.5, atol=0)
    elif name == "spring_damper":
        np.testing.assert_allclose(ours["it.F"], -5.0 * 0.2 - 0.3 * -0.1, atol=1e-15)
    else:  # counting down by 2 from 5, u held above the threshold since the start
        k = np.arange(len(t))
        np.testing.assert_array_equal(ours["it.count"], 5 - 2 * k)
        np.testing.assert_array_equal(ours["it.y"], 0.5 * (5 - 2 * k))
        np.testing.assert_array_equal(ours["it.odd"], 1.0)
        np.testing.assert_array_equal(ours["it.above"], 1.0)
        np.testing.assert_array_equal(ours["it.crossings"], 0.0)


@pytest.mark.parametrize("fault", ["c", "pythonfmu"])
def test_foreign_fmu_refusing_its_parameters_is_named_with_its_own_message(fault, c_fmus, py_fmus):
    if fault == "c":
        fmu, values = c_fmus["event_counter"], {"direction": "sideways"}
        expected = "direction must be 'up' or 'down', got 'sideways'"
    else:
        fmu, values, expected = py_fmus["bouncing_ball"], {"mode": "roll"}, "mode must be 'bounce' or 'stick'"
    with pytest.raises(SimulationError) as info:
        run_ours_alone(fmu, values, 0.1, 0.01)
    message = str(info.value)
    assert "component 'it'" in message and "fmi2ExitInitializationMode" in message
    assert expected in message


# -- the two-FMU oscillator --------------------------------------------------------------

M, K, D, X0, V0 = 1.0, 4 * math.pi**2, 0.4, 1.0, 0.0


def oscillator(c_fmus) -> System:
    system = System("oscillator")
    system.add_component("mass", c_fmus["mass"])
    system.add_component("spring", c_fmus["spring_damper"])
    system.connect("mass.x", "spring.x")
    system.connect("mass.v", "spring.v")
    system.connect("spring.F", "mass.F")
    for ref, value in (("mass.m", M), ("mass.x0", X0), ("mass.v0", V0), ("spring.k", K), ("spring.d", D)):
        system.set(ref, value)
    return system


def coupling_recursion(h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """What the master must compute: the force of the state at t_k, held over the step."""
    x, v = np.empty(n + 1), np.empty(n + 1)
    x[0], v[0] = X0, V0
    for k in range(n):
        a = (-K * x[k] - D * v[k]) / M
        x[k + 1] = x[k] + (v[k] * h + 0.5 * a * h * h)
        v[k + 1] = v[k] + a * h
    return x, v


def exact_position(t: np.ndarray) -> np.ndarray:
    """x(t) of m x'' + d x' + k x = 0 (underdamped), x(0) = X0, x'(0) = V0."""
    sigma = D / (2 * M)
    omega = math.sqrt(K / M - sigma**2)
    return np.exp(-sigma * t) * (X0 * np.cos(omega * t) + (V0 + sigma * X0) / omega * np.sin(omega * t))


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_oscillator_split_across_two_c_fmus(algorithm, c_fmus):
    """Mass and spring-damper in separate FMUs: the master's data flow exactly, and the
    analytic solution to the first order the explicit coupling has."""
    system = oscillator(c_fmus)
    errors = []
    for h in (2e-3, 1e-3):
        result = simulate(system, MasterSettings(stop_time=2.0, step=h, algorithm=algorithm))
        n = len(result) - 1
        assert n == round(2.0 / h)
        x, v = coupling_recursion(h, n)
        np.testing.assert_allclose(result["mass.x"], x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(result["mass.v"], v, rtol=0, atol=1e-12)
        # the spring sees the mass's state of the same instant (feedthrough propagated),
        # and the mass's acceleration output its force
        np.testing.assert_allclose(result["spring.F"], -K * x - D * v, rtol=0, atol=1e-12)
        np.testing.assert_allclose(result["mass.a"], result["spring.F"] / M, rtol=0, atol=0)
        errors.append(np.max(np.abs(result["mass.x"] - exact_position(result["time"]))))
    assert errors[1] < 0.016  # 1.3 % of the initial amplitude after two periods
    assert 1.8 < errors[0] / errors[1] < 2.2  # first order


# =====================================================================================
# pythonfmu stand-ins: events, feedthrough, Integer/Boolean/String
# =====================================================================================

G, E, H0, V_MIN = 9.81, 0.8, 1.0, 0.5


def exact_ball(t: np.ndarray, e: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Height and number of impacts at times ``t``, and the time the ball comes to rest."""
    impacts, speed = [math.sqrt(2 * H0 / G)], []
    w = G * impacts[0]  # impact speed
    while True:
        u = e * w
        if u < V_MIN:
            u = 0.0
        speed.append(u)
        if u == 0.0:
            break
        impacts.append(impacts[-1] + 2 * u / G)
        w = u
    rest = impacts[-1]
    height, count = np.empty_like(t), np.empty_like(t)
    for i, ti in enumerate(t):
        j = int(np.searchsorted(impacts, ti, side="right"))  # impacts at or before ti
        count[i] = j
        if j == 0:
            height[i] = H0 - 0.5 * G * ti**2
        elif speed[j - 1] == 0.0:
            height[i] = 0.0  # resting
        else:
            s = ti - impacts[j - 1]
            height[i] = speed[j - 1] * s - 0.5 * G * s**2
    return height, count, rest


@pytest.mark.parametrize("mode", ["bounce", "stick"])
def test_bouncing_ball_events_inside_the_step(mode, py_fmus):
    fmu = py_fmus["bouncing_ball"]
    values = {"e": E, "h0": H0, "v_min": V_MIN, "mode": mode}
    # pythonfmu writes no <InitialUnknowns>, so fmpy's validator refuses its FMUs
    theirs = run_fmpy_alone(fmu, values, 4.0, 0.01, validate=False)
    ours = run_ours_alone(fmu, values, 4.0, 0.01)
    assert set(assert_same_outputs(theirs, ours)) == {"h", "v", "bounces", "impact", "resting"}

    t = ours["time"]
    height, count, rest = exact_ball(t, E if mode == "bounce" else 0.0)
    np.testing.assert_allclose(ours["it.h"], height, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(ours["it.bounces"], count)
    assert count[-1] == (10 if mode == "bounce" else 1)
    # impact: the step ending at t_k held an impact; resting from the last impact on
    np.testing.assert_array_equal(ours["it.impact"][1:], np.diff(count) > 0)
    np.testing.assert_array_equal(ours["it.resting"], t >= rest)
    assert np.all(ours["it.h"] >= 0)


def test_logic_alone_gives_fmpys_outputs(py_fmus):
    values = {"x": 0.3, "n": 4, "flag": True, "word": "hello", "k": 1.5, "limit": 4, "tag": "foreign"}
    theirs = run_fmpy_alone(py_fmus["logic"], values, 0.1, 0.01, validate=False)
    ours = run_ours_alone(py_fmus["logic"], values, 0.1, 0.01)
    assert set(assert_same_outputs(theirs, ours)) == {
        "y",
        "n_echo",
        "over",
        "quiet",
        "flags",
        "tag_length",
        "word_length",
    }
    assert ours["it.word_length"][-1] == 5  # a String input set as a start value
    np.testing.assert_allclose(ours["it.y"], 1.5 * 0.3 + 4, atol=1e-15)
    np.testing.assert_array_equal(ours["it.flags"], np.arange(11))
    assert ours["it.over"].all() and not ours["it.quiet"].any()
    assert ours["it.tag_length"][0] == len("foreign")


def test_integer_and_boolean_signals_between_foreign_fmus(py_fmus, c_fmus):
    """Ball -> logic -> counter: Integer, Boolean and Real connections, through pythonfmu
    feedthrough (undeclared, so every output depends on every input) into a C FMU."""
    system = System("mixed")
    system.add_component("ball", py_fmus["bouncing_ball"])
    system.add_component("logic", py_fmus["logic"])
    system.add_component("counter", c_fmus["event_counter"])
    system.connect("ball.bounces", "logic.n")  # Integer
    system.connect("ball.impact", "logic.flag")  # Boolean
    system.connect("ball.h", "logic.x")  # Real
    system.connect("logic.over", "counter.enable")  # Boolean, computed from an Integer
    system.connect("logic.n_echo", "counter.increment")  # Integer, fed through
    system.connect("ball.h", "counter.u")  # one output to two inputs
    for ref, value in (
        ("ball.e", E),
        ("ball.h0", H0),
        ("ball.v_min", V_MIN),
        ("logic.k", 2.0),
        ("logic.limit", 3),
        ("counter.threshold", 0.5),
    ):
        system.set(ref, value)
    # Jacobi: every component steps from the inputs at the start of the step
    r = simulate(system, MasterSettings(stop_time=4.0, step=0.01, algorithm="jacobi"))
    h, n, impact = r["ball.h"], r["ball.bounces"], r["ball.impact"].astype(bool)
    # feedthrough: logic's outputs follow the ball's outputs of the same instant
    np.testing.assert_allclose(r["logic.y"], 2.0 * h + n, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r["logic.n_echo"], n)
    np.testing.assert_array_equal(r["logic.over"], n >= 3)
    np.testing.assert_array_equal(r["logic.quiet"], ~impact)
    # states: each step counts what its inputs were at its start
    np.testing.assert_array_equal(r["logic.flags"], np.concatenate([[0], np.cumsum(impact[:-1])]))
    expected_count = np.concatenate([[0], np.cumsum(np.where(n >= 3, n, 0)[:-1])])
    np.testing.assert_array_equal(r["counter.count"], expected_count)
    np.testing.assert_array_equal(r["counter.above"], h > 0.5)
    rises = (h[1:-1] > 0.5) & (h[:-2] <= 0.5)  # an upward crossing seen at t_k counts at t_k+1
    np.testing.assert_array_equal(r["counter.crossings"][2:], np.cumsum(rises))
    assert r["counter.crossings"][-1] == 1  # only the first bounce rises above 0.5 m
    assert n[-1] == 10 and r["counter.count"][-1] > 1000  # the counter ran on Integer input


def test_string_connections_are_refused_when_made(py_fmus, c_fmus):
    """The master carries signals as numbers: a String wire is an error at once, not a
    crash at the first step."""
    system = System("strings")
    system.add_component("counter", c_fmus["event_counter"])
    system.add_component("logic", py_fmus["logic"])
    with pytest.raises(SimuunError, match=r"counter.status -> logic.word: String signals cannot be connected"):
        system.connect("counter.status", "logic.word")
    assert system.connections == []


# =====================================================================================
# Our FMUs in fmpy
# =====================================================================================

OURS_ALONE = {
    "gait": {
        "joint[*].amplitude": 0.4,
        "frequency": 1.3,
        "phase_lag": 0.7,
        "offset": 0.05,
        "amplitude_in": 0.1,
        "frequency_in": 0.2,
        "offset_in": -0.02,
    },
    "drag_model": {
        "lambda_t": 2.0,
        "lambda_n": 12.0,
        "link[*].theta": 0.3,
        "link[*].vx": 0.2,
        "link[*].vy": -0.1,
        "link[*].omega": 0.5,
        "link[3].vx": -0.4,
        "distributed": True,
    },
    "body_chain": {
        "link[*].mass": 0.12,
        "heading0": 0.2,
        "joint[*].angle_ref": 0.25,
        "joint[*].rate_ref": 0.5,
        "joint[*].acceleration_ref": -0.2,
        "link[*].fx": 0.01,
        "link[2].fy": -0.03,
        "link[5].torque": 0.002,
    },
}


@pytest.mark.parametrize("kind", OURS_ALONE)
def test_our_fmu_alone_gives_the_same_outputs_in_fmpy(kind, swimmer7):
    fmu = swimmer7[kind]
    model = Model.load(fmu)
    values = {}  # fmpy takes plain names: expand our wildcards
    for pattern, value in OURS_ALONE[kind].items():
        for var, _ in model.match(pattern):
            values[var.name] = value
    output = numeric_outputs(fmu)
    theirs = run_fmpy_alone(fmu, values, 0.5, 0.01, output)
    ours = run_ours_alone(fmu, values, 0.5, 0.01, output)
    assert set(assert_same_outputs(theirs, ours)) == set(output)
    # the outputs are not trivial, and the states evolve, so the comparison means something
    assert all(np.abs(ours[f"it.{n}"]).max() > 1e-6 for n in output)
    if kind != "drag_model":  # the drag model is stateless: constant inputs, constant forces
        assert sum(np.ptp(ours[f"it.{n}"]) > 1e-6 for n in output) > len(output) // 2


# =====================================================================================
# Our swimmer .ssp in fmpy's SSP runner
# =====================================================================================


def bindings_for_fmpy(ssp: Path) -> ParameterSet:
    """The SSD's parameter bindings, as fmpy's runner wants them passed.

    fmpy's ``simulate_ssp`` reads an SSD's bindings but applies only the parameter set it
    is given, with names prefixed by the component; and it sets a Boolean to
    ``value != 0.0``, which is true for the text "false", so Booleans become bools here.
    It cannot set a String at all: those are left to the start values the written FMU
    copies carry (the gait's ``law``).
    """
    ssd = read_ssd(str(ssp))  # also validates the SSD against the SSP 1.0 schema
    parameters = []
    for component in ssd.system.elements:
        for binding in component.parameterBindings:
            for parameter_set in binding.parameterValues:
                for p in parameter_set.parameters:
                    if p.type == "String":
                        continue
                    value = p.value == "true" if p.type == "Boolean" else p.value
                    parameters.append(Parameter(name=f"{component.name}.{p.name}", type=p.type, value=value))
    return ParameterSet(name="bindings", parameters=parameters)


def test_swimmer_ssp_runs_in_fmpys_ssp_runner(fmu_dir, tmp_path):
    swimmer = Swimmer(amplitude=math.radians(40), lambda_n=8.0, coupling="separate")  # not the FMUs' defaults
    system = swimmer.system(fmu_dir)
    path = write_ssp(system, tmp_path / "swimmer.ssp", {"stop_time": 2, "step": 0.01})
    parameters = bindings_for_fmpy(path)
    names = {p.name for p in parameters.parameters}
    assert {"gait.joint[3].amplitude", "drag.lambda_n", "drag.distributed"} <= names

    theirs = simulate_ssp(str(path), stop_time=2.0, step_size=0.01, parameter_set=parameters)
    ours = simulate(system, MasterSettings(stop_time=2.0, step=0.01))

    # fmpy labels each row with the start of the step whose results it holds
    assert len(theirs) == len(ours) - 1
    np.testing.assert_allclose(theirs["time"], ours["time"][:-1], rtol=0, atol=1e-12)
    after = ours[1:]
    # the SSD declares every output, so fmpy records the body's positions too
    assert {"body.link[4].x", "body.com.y", "drag.link[7].fy"} <= set(theirs.dtype.names)

    # the gait has no inputs: exactly the same in both masters (its parameters were applied)
    for i in range(1, 7):
        for q in ("angle", "rate", "acceleration"):
            name = f"gait.joint[{i}].{q}"
            np.testing.assert_allclose(theirs[name], after[name], rtol=0, atol=1e-12)
    assert np.max(theirs["gait.joint[1].angle"]) == pytest.approx(math.radians(40), rel=1e-3)

    # fmpy's first step sees every input at 0 (it propagates nothing at t = 0): a straight body
    assert theirs["body.joint[3].angle"][0] == 0.0 and abs(after["body.joint[3].angle"][0]) > 0.1
    # from then on its plain Jacobi loop, with the drag a step behind, stays close to ours
    for i in range(1, 8):
        for q in ("x", "y"):
            np.testing.assert_allclose(
                theirs[f"body.link[{i}].{q}"][1:],
                after[f"body.link[{i}].{q}"][1:],
                rtol=0,
                atol=0.015,
                err_msg=f"link[{i}].{q}",
            )
        np.testing.assert_allclose(
            theirs[f"body.link[{i}].theta"][1:], after[f"body.link[{i}].theta"][1:], rtol=0, atol=0.03
        )
    # fmpy reads the body right after its step, before new inputs: its joint angles are
    # the second-order Taylor prediction from the gait at the step's start; ours, read
    # after propagation, are the gait's own angles at the end of the step
    h = 0.01
    for i in (1, 3, 6):
        angle = f"body.joint[{i}].angle"
        q, qd, qdd = (theirs[f"gait.joint[{i}].{name}"][:-1] for name in ("angle", "rate", "acceleration"))  # t_k
        np.testing.assert_allclose(theirs[angle][1:], q + qd * h + 0.5 * qdd * h**2, rtol=0, atol=1e-12)
        np.testing.assert_allclose(after[angle], after[f"gait.joint[{i}].angle"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(theirs[angle][1:], after[angle][1:], rtol=0, atol=1e-4)  # O(h^3) apart

    # and it swims the same way: the middle link's net displacement
    def displacement(r):
        return np.array(
            [r["body.link[4].x"][-1] - r["body.link[4].x"][0], r["body.link[4].y"][-1] - r["body.link[4].y"][0]]
        )

    d_theirs, d_ours = displacement(theirs), displacement(after)
    assert np.linalg.norm(d_ours) > 0.25
    assert np.dot(d_theirs, d_ours) / (np.linalg.norm(d_theirs) * np.linalg.norm(d_ours)) > math.cos(0.03)
    assert np.linalg.norm(d_theirs) / np.linalg.norm(d_ours) == pytest.approx(1.0, abs=0.03)


def test_simuun_run_co_simulates_a_loose_ssd_of_foreign_fmus(c_fmus, tmp_path, capsys):
    """A loose .ssd naming FMUs made by another tool, run from the command line."""
    from fmpy.util import read_csv

    from orchestrator.ssp import write_ssd
    from simuun.cli import main

    system = oscillator(c_fmus)
    ssd = write_ssd(system, tmp_path / "oscillator.ssd", {"stop_time": 2.0, "step": 1e-3})
    assert main(["run", str(ssd), "--json", "--out", str(tmp_path / "run.csv")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rows"] == 2001 and "U" not in summary  # no body chain, no swimming figures
    ran = read_csv(tmp_path / "run.csv")
    x, v = coupling_recursion(1e-3, 2000)
    np.testing.assert_allclose(ran["mass.x"], x, rtol=0, atol=1e-12)

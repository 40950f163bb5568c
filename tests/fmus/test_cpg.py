"""The neural CPG (report 3.2.2): configuration, neurons, network dynamics, muscles and
the FMU. Co-simulated swimming is in test_cpg_swimming.py."""

from __future__ import annotations

import copy
import ctypes
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import built_with_and_without_kernel, run_without_simuun
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmus.body_chain.dynamics import Chain, link_inertia
from fmus.cpg import neural
from fmus.cpg.lamprey import DEFAULT_CONFIG
from fmus.cpg.muscle import MuscleGains, joint_torque
from fmus.cpg.neural import CpgConfigError, Network, compiled_kernel, load_config, parse_config
from fmus.integrate import StepFailure, dopri5
from orchestrator import MasterSettings, System, simulate
from orchestrator.errors import SimulationError
from simuun.build import BuildError, FmuSpec, build_fmu, compile_kernel

# -- helpers -------------------------------------------------------------------------------


def run_network(net: Network, y0: np.ndarray, schedule, stop: float, h: float = 0.01):
    """Motoneuron outputs (T, segments, 2) every ``h`` s; ``schedule(t)`` gives the tonic
    inputs over the step from t (held, as the FMU holds them)."""
    y, guess, out = y0.copy(), None, []
    for k in range(int(round(stop / h))):
        y, guess, _ = dopri5(net.field(schedule(k * h)), k * h, y, (k + 1) * h, 1e-4, 1e-6, guess)
        out.append(net.motoneuron_output(y))
    return h * np.arange(1, len(out) + 1), np.array(out)


def constant(left: float, right: float):
    return lambda t: (left, right)


def rhythm(t: np.ndarray, m: np.ndarray, segment: int, since: float) -> tuple[float, float]:
    """Frequency (Hz, from interpolated upward zero crossings of M_L - M_R) and the
    peak-to-peak amplitude of the left motoneuron of ``segment`` (0-based) after ``since``."""
    w = t >= since
    x = m[w, segment, 0] - m[w, segment, 1]
    x = x - x.mean()
    tw = t[w]
    k = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    crossings = tw[k] - x[k] * (tw[k + 1] - tw[k]) / (x[k + 1] - x[k])
    assert len(crossings) >= 4, "no sustained oscillation"
    return (len(crossings) - 1) / (crossings[-1] - crossings[0]), float(np.ptp(m[w, segment, 0]))


def whole_cycles(t: np.ndarray, m: np.ndarray, start: float, stop: float) -> np.ndarray:
    """Mask of the whole cycles of segment 10 between ``start`` and ``stop``, so that means
    over it are free of part-cycle bias."""
    w = (t >= start) & (t <= stop)
    x = m[:, 9, 0] - m[:, 9, 1] - (m[w, 9, 0] - m[w, 9, 1]).mean()
    up = np.nonzero(w[:-1] & w[1:] & (x[:-1] < 0) & (x[1:] >= 0))[0]
    return (t > t[up[0]]) & (t <= t[up[-1]])


def phase_lags(t: np.ndarray, m: np.ndarray, frequency: float, since: float) -> np.ndarray:
    """Cycles by which segment k+1 lags segment k (> 0: the wave runs head to tail)."""
    w = t >= since
    x = m[w, :, 0] - m[w, :, 1]
    c = (x - x.mean(axis=0)).T @ np.exp(-2j * np.pi * frequency * t[w])
    return -np.angle(c[1:] * np.conj(c[:-1])) / (2 * np.pi)


@pytest.fixture(scope="module")
def network() -> Network:
    return Network(load_config())


# -- configuration ------------------------------------------------------------------------


def test_default_configuration_is_the_reports_set_up():
    """20 segmental oscillators; every third drives one of the 6 joints of the 7-link body."""
    config = load_config()
    assert config.segments == 20
    assert config.joint_map(6) == (3, 6, 9, 12, 15, 18)
    assert load_config("") == config
    for name, theta in (("E", -0.2), ("C", 0.5), ("L", 8.0), ("M", 0.1)):  # Ekeberg (1993)
        assert config.neurons[name].theta == theta


def test_a_json_file_gives_the_same_network_as_the_bundled_default(tmp_path):
    path = tmp_path / "cpg.json"
    path.write_text(json.dumps(DEFAULT_CONFIG))
    assert load_config(path) == load_config()


def _broken(change) -> dict:
    data = copy.deepcopy(DEFAULT_CONFIG)
    change(data)
    return data


BROKEN = {
    "weight not a number": (
        lambda d: d["connections"][3].update(weight="x"),
        "cpg config: connections[3].weight must be a number, got text",
    ),
    "unknown neuron type": (
        lambda d: d["connections"][0].update(to="Q"),
        "cpg config: connections[0].to must be one of E, C, L, M, got text",
    ),
    "negative reach": (
        lambda d: d["connections"][10].update(up=-1),
        "cpg config: connections[10].up must be at least 0, got -1",
    ),
    "missing time constant": (lambda d: d["neurons"]["C"].pop("tau_d"), "cpg config: neurons.C.tau_d is missing"),
    "zero time constant": (
        lambda d: d["neurons"]["E"].update(tau_a=0),
        "cpg config: neurons.E.tau_a must be positive, got 0",
    ),
    "misspelt key": (lambda d: d.update(segmets=20), "cpg config: segmets is not a known key"),
    "segment out of range": (
        lambda d: d.update(joint_segments=[1, 2, 21]),
        "cpg config: joint_segments[2] must be a segment number from 1 to 20, got 21",
    ),
    "side": (
        lambda d: d["connections"][4].update(side="left"),
        "cpg config: connections[4].side must be one of same, opposite, got text",
    ),
}


@pytest.mark.parametrize("case", BROKEN)
def test_configuration_errors_name_the_key_and_the_fault(case):
    change, message = BROKEN[case]
    with pytest.raises(CpgConfigError) as info:
        parse_config(_broken(change))
    assert str(info.value).startswith(message), str(info.value)


def test_configuration_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"segments": 20,')
    with pytest.raises(CpgConfigError, match="bad.json.*not valid JSON"):
        load_config(bad)
    with pytest.raises(CpgConfigError, match="missing.json': no such file$"):
        load_config(tmp_path / "missing.json")
    bad.write_text(json.dumps(_broken(lambda d: d["tonic"].update(E=-1))))
    with pytest.raises(CpgConfigError, match=r"tonic.E must be non-negative, got -1 \(in .*bad.json"):
        load_config(bad)
    with pytest.raises(CpgConfigError, match="joint_segments lists 3 segments but the body has 6 joints"):
        parse_config(_broken(lambda d: d.update(joint_segments=[2, 4, 6]))).joint_map(6)


def test_synapses_reach_the_configured_segments_with_their_weights(network):
    """Default: Ekeberg's weights within a segment, plus 0.3 of each over the source's segment
    and the two above it. E excites its own side, C inhibits the other."""
    w, n = network.weights, network.n_neurons
    E, C = 0, 1
    src = network.index(10, 0, E)  # left E of segment 11
    column = w[:n, src]  # its excitatory targets
    assert column[network.index(10, 0, C)] == pytest.approx(1.3 * 3.0)
    assert column[network.index(9, 0, C)] == pytest.approx(0.3 * 3.0)
    assert column[network.index(8, 0, C)] == pytest.approx(0.3 * 3.0)
    assert column[network.index(7, 0, C)] == 0 and column[network.index(11, 0, C)] == 0
    assert column[network.index(10, 1, C)] == 0  # no excitation across the midline
    assert not w[n:, src].any()  # and no inhibition at all
    inhibitory = w[n:, network.index(10, 0, C)]  # left C: crossed inhibition
    assert inhibitory[network.index(10, 1, E)] == pytest.approx(1.3 * 2.0)
    assert inhibitory[network.index(10, 0, E)] == 0


# -- the neuron ------------------------------------------------------------------------------


def test_neuron_output_function():
    """u = max(0, 1 - exp((Theta - xi+) Gamma) - xi- - mu A), by hand for one E neuron."""
    net = Network(load_config())
    n = net.n_neurons
    i = net.index(0, 0, 0)
    theta, gamma, mu = -0.2, 1.8, 0.3
    for xp, xm, a in ((1.0, 0.1, 0.2), (0.5, 0.0, 0.0), (-0.2, 0.0, 0.0), (2.0, 0.4, 1.0)):
        y = np.zeros(3 * n)
        y[i], y[n + i], y[2 * n + i] = xp, xm, a
        expected = max(0.0, 1 - math.exp((theta - xp) * gamma) - xm - mu * a)
        assert net.output(y)[i] == pytest.approx(expected, abs=1e-15)
    assert net.output(np.full(3 * n, -1e3)).min() == 0.0  # no overflow below threshold


def test_synaptic_states_relax_with_tau_d_to_the_tonic_drive():
    """With no synapses, xi+ of each type follows w I (1 - exp(-t / tau_D)) exactly."""
    data = copy.deepcopy(DEFAULT_CONFIG)
    data["connections"] = []
    net = Network(parse_config(data))
    y = np.zeros(net.n_states)
    t_end = 0.05
    y, _, _ = dopri5(net.field((1.5, 0.5)), 0.0, y, t_end, 1e-10, 1e-12)
    for t, name in enumerate("ECLM"):
        tau = data["neurons"][name]["tau_d"]
        for side, drive in ((0, 1.5), (1, 0.5)):
            expected = data["tonic"][name] * drive * (1 - math.exp(-t_end / tau))
            assert y[net.index(4, side, t)] == pytest.approx(expected, rel=1e-7)


# -- the network ------------------------------------------------------------------------------


def test_oscillation_is_a_limit_cycle(network):
    """Left first, right first or from random states: the same frequency and amplitude."""
    rng = np.random.default_rng(7)
    starts = [network.initial_state(0.1), network.initial_state(-0.1), rng.uniform(0.0, 1.0, network.n_states)]
    rhythms = []
    for y0 in starts:
        t, m = run_network(network, y0, constant(1.0, 1.0), 5.0)
        rhythms.append(rhythm(t, m, 9, since=2.5))
    f, amp = np.array(rhythms).T
    assert f.min() > 1.0 and amp.min() > 0.3  # a sustained oscillation
    np.testing.assert_allclose(f, f[0], rtol=0.01)
    np.testing.assert_allclose(amp, amp[0], rtol=0.01)


def test_frequency_and_amplitude_rise_with_the_tonic_drive(network):
    """Ekeberg's network speeds up and grows with brainstem drive; both curves are monotonic."""
    f, amp = [], []
    for drive in (0.5, 1.0, 2.0, 3.0):
        t, m = run_network(network, network.initial_state(), constant(drive, drive), 4.0)
        fi, ai = rhythm(t, m, 9, since=2.0)
        f.append(fi)
        amp.append(ai)
    assert np.all(np.diff(f) > 0.1), f
    assert np.all(np.diff(amp) > 0.01), amp
    assert 1.5 < f[0] and f[-1] < 8.0, f  # lamprey swimming frequencies


def _reversed(data: dict) -> dict:
    data = copy.deepcopy(data)
    for c in data["connections"]:
        c["up"], c["down"] = c["down"], c["up"]
    return data


@pytest.mark.parametrize("direction", ["head to tail", "tail to head"])
def test_wave_travels_in_the_configured_direction(direction):
    """Projections up the chain make the head lead (default); swapped, the tail leads."""
    data = DEFAULT_CONFIG if direction == "head to tail" else _reversed(DEFAULT_CONFIG)
    net = Network(parse_config(data))
    t, m = run_network(net, net.initial_state(), constant(1.0, 1.0), 4.0)
    f, _ = rhythm(t, m, 9, since=2.0)
    lags = phase_lags(t, m, f, since=2.0)[2:17]  # between the joint segments 3 .. 18
    sign = 1 if direction == "head to tail" else -1
    assert np.all(sign * lags > 0.03), lags
    # about one wave along the joints, as the explicit gait's 2 pi / N per joint
    assert 0.7 < abs(lags.sum()) < 1.3, lags.sum()


def test_step_in_left_tonic_input_quickly_strengthens_the_left_motoneurons(network):
    """Fig. 8: I_L steps from 1 to 1.3 at t = 3 s; within two cycles the left bursts grow and
    the mean left-right difference of the joint motoneurons turns positive, steering left."""
    joints = np.array(load_config().joint_map(6)) - 1
    t, m = run_network(network, network.initial_state(), lambda t: (1.3 if t >= 3.0 - 1e-9 else 1.0, 1.0), 6.0)
    before, after = whole_cycles(t, m, 1.5, 3.0), whole_cycles(t, m, 3.6, 6.0)  # 2 cycles after
    diff = m[:, joints, 0] - m[:, joints, 1]
    assert abs(diff[before].mean()) < 0.005
    assert diff[after].mean() > 0.02
    assert np.ptp(m[after][:, joints, 0]) > 1.05 * np.ptp(m[before][:, joints, 0])


# -- muscles --------------------------------------------------------------------------------------

GAINS = MuscleGains(alpha=0.3, beta=0.2, gamma=1.5, delta=0.01)


def test_active_term_is_alpha_times_the_right_minus_left_activity():
    assert joint_torque(0.2, 0.7, 0.0, 0.0, GAINS) == pytest.approx(0.3 * 0.5)
    assert joint_torque(0.7, 0.2, 0.0, 0.0, GAINS) == pytest.approx(-0.3 * 0.5)


def test_stiffness_term_restores_with_activity_plus_tonus():
    for angle in (0.3, -0.2):
        torque = joint_torque(0.4, 0.4, angle, 0.0, GAINS)
        assert torque * angle < 0  # restores
        assert torque == pytest.approx(-0.2 * (0.8 + 1.5) * angle)  # beta (M_L + M_R + gamma) phi
    assert abs(joint_torque(0.9, 0.9, 0.3, 0.0, GAINS)) > abs(joint_torque(0.1, 0.1, 0.3, 0.0, GAINS))


def test_damping_term_opposes_the_joint_rate():
    for rate in (2.0, -1.0):
        torque = joint_torque(0.0, 0.0, 0.0, rate, GAINS)
        assert torque * rate < 0 and torque == pytest.approx(-0.01 * rate)


def test_terms_add_and_gains_must_be_non_negative():
    expected = 0.3 * (0.1 - 0.6) - 0.2 * (0.7 + 1.5) * 0.25 - 0.01 * 3.0
    assert joint_torque(0.6, 0.1, 0.25, 3.0, GAINS) == pytest.approx(expected)
    with pytest.raises(ValueError, match="muscle gain delta"):
        MuscleGains(0.3, 0.2, 1.5, -0.01)


def test_left_muscle_bends_the_body_concave_to_the_left():
    """Left activity alone on a resting 2-link chain: the joint angle falls and both link
    ends swing to the left (+n, the left normal), so the left side is the concave one."""
    chain = Chain([0.1, 0.1], [0.1, 0.1], link_inertia([0.1, 0.1], [0.1, 0.1], [0.0, 0.0]))
    torque = joint_torque([0.5], [0.0], [0.0], [0.0], GAINS)
    y, _, _ = dopri5(
        lambda t, y: chain.torque_rhs(y, torque, np.zeros((2, 2)), np.zeros(2)), 0.0, np.zeros(8), 0.05, 1e-10, 1e-12
    )
    theta = y[2:4]
    assert theta[1] - theta[0] < 0
    centres = chain.positions(y[0:2], theta)
    head_tip = centres[0] + 0.05 * np.array([np.cos(theta[0]), np.sin(theta[0])])
    tail_tip = centres[1] - 0.05 * np.array([np.cos(theta[1]), np.sin(theta[1])])
    assert head_tip[1] > 0 and tail_tip[1] > 0  # body along +x, the left normal is +y


# -- the FMU ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cpg7(fmu_dir):
    return build_fmu(FmuSpec("cpg", 7), fmu_dir)


def test_cpg_fmu_validates_and_declares_its_true_dependencies(cpg7, fmu_dir):
    assert validate_fmu(str(cpg7)) == []
    md = read_model_description(str(cpg7))
    deps = {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}
    assert deps["joint[4].torque"] == {"joint[4].angle", "joint[4].rate"}
    assert deps["segment[20].left"] == set() and deps["segment[1].right"] == set()
    # the muscles as a spring-damper are functions of the neural state alone
    assert deps["joint[4].active_torque"] == deps["joint[4].stiffness"] == deps["joint[1].damping"] == set()
    assert deps["joint[2].active_torque_mid"] == deps["joint[6].stiffness_mid"] == set()
    assert len(deps) == 2 * 20 + 6 + 3 * 6 + 2 * 6  # and the active torque and stiffness mid-step
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert {"tonic_left", "tonic_right", "joint[6].angle", "joint[1].rate"} <= inputs
    assert validate_fmu(str(build_fmu(FmuSpec("cpg", 3), fmu_dir))) == []


def test_cpg_fmu_oscillates_from_its_own_resources_without_simuun(cpg7, tmp_path):
    """The default configuration travels inside the FMU: a fresh interpreter that cannot
    import simuun runs it with fmpy and gets alternating left and right bursts."""
    proc = run_without_simuun(
        f"""
import fmpy
r = fmpy.simulate_fmu({str(cpg7)!r}, stop_time=1.0, step_size=0.01, output_interval=0.01,
                      output=['segment[10].left', 'segment[10].right'])
late = r['time'] > 0.5
import numpy as np
left, right = r['segment[10].left'][late], r['segment[10].right'][late]
print(left.max(), right.max(), np.corrcoef(left, right)[0, 1])
""",
        tmp_path,
    )
    left, right, correlation = map(float, proc.stdout.split()[-3:])
    assert left > 0.3 and right > 0.3 and correlation < -0.5  # the two sides alternate


def test_cpg_fmu_state_is_saved_and_restored_whole(cpg7, tmp_path):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(cpg7))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(cpg7), str(tmp_path / "x")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="cpg",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    outs = [vr[f"segment[{k}].left"] for k in range(1, 21)] + [vr["joint[3].torque"]]
    h = 0.01
    for k in range(50):
        fmu.doStep(k * h, h)
    state = fmu.getFMUstate()
    fmu.setReal([vr["tonic_left"], vr["joint[3].angle"]], [1.2, 0.1])

    def leg() -> list[float]:
        values = []
        for k in range(50, 80):
            fmu.doStep(k * h, h)
            values += fmu.getReal(outs)
        return values

    first = leg()
    fmu.setFMUstate(state)
    fmu.setReal([vr["tonic_left"], vr["joint[3].angle"]], [1.2, 0.1])
    assert leg() == first
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()


def test_midpoint_outputs_are_the_muscles_half_a_step_back(cpg7):
    """With ``midpoint_outputs`` each step is integrated in two halves and the muscles at the
    middle are published beside those at the end: the values a run at half the step gives at
    those times (the same integration but for where its steps fall: to the tolerance, 1e-4,
    where the muscles change by some 0.03 in half a step)."""
    runs = {}
    for midpoint, step in ((True, 0.02), (False, 0.01)):
        system = System("cpg_only")
        system.add_component("cpg", cpg7)
        system.set("cpg.midpoint_outputs", midpoint)
        system.set("cpg.tonic_left", 1.2)
        runs[midpoint] = simulate(system, MasterSettings(stop_time=0.6, step=step))
    whole, halves = runs[True], runs[False]
    for q in ("active_torque", "stiffness"):
        np.testing.assert_allclose(whole[f"cpg.joint[3].{q}_mid"][1:], halves[f"cpg.joint[3].{q}"][1::2], atol=1e-4)
        np.testing.assert_allclose(whole[f"cpg.joint[3].{q}"], halves[f"cpg.joint[3].{q}"][::2], atol=1e-4)
        assert np.abs(whole[f"cpg.joint[3].{q}_mid"][1:] - whole[f"cpg.joint[3].{q}"][1:]).max() > 0.01


def test_bad_configuration_stops_the_run_with_the_configs_message(cpg7, tmp_path):
    path = tmp_path / "few.json"
    path.write_text(json.dumps(_broken(lambda d: d.update(segments=12))))
    system = System("cpg_only")
    system.add_component("cpg", cpg7)
    system.set("cpg.config", str(path))
    with pytest.raises(SimulationError, match="cpg config: segments must be 20 for this FMU"):
        simulate(system, MasterSettings(stop_time=0.1, step=0.01))


# -- the compiled kernel ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    """``neural_kernel.c`` compiled as a CPG FMU's build compiles it."""
    library = tmp_path_factory.mktemp("kernel") / "neural_kernel.so"
    assert compile_kernel(Path(neural.__file__).with_name("neural_kernel.c"), library), "no C compiler"
    return compiled_kernel(ctypes.CDLL(str(library)))


def test_compiled_kernel_integrates_the_networks_equations_by_the_same_method(network, kernel):
    """The kernel's Dormand-Prince on its own right-hand side gives, communication step by
    step from the same state and step guess, what fmus.integrate.dopri5 gives on
    Network.field: the same state and next step size to round-off, through a change of the
    tonic drives and every neuron switching on and off."""
    compiled = Network(network.config, kernel)
    y, h = network.initial_state(), None
    activities = []
    for k in range(100):
        tonic = (1.0, 1.0) if k < 50 else (1.3, 0.7)
        z, g = compiled.integrate(tonic, k * 0.01, y, (k + 1) * 0.01, 1e-4, 1e-6, h)
        y, h = network.integrate(tonic, k * 0.01, y, (k + 1) * 0.01, 1e-4, 1e-6, h)
        np.testing.assert_allclose(z, y, rtol=1e-11, atol=1e-13)
        assert g == pytest.approx(h, rel=1e-7)  # from the error estimate, a difference: less exact
        activities.append(network.output(y))
    activities = np.array(activities)
    switching = (activities == 0).any(axis=0) & (activities > 0.1).any(axis=0)
    assert switching.sum() == network.n_neurons  # every neuron's cut at zero is crossed


def test_compiled_kernel_fails_a_step_as_the_numpy_form_does(network, kernel):
    for net in (network, Network(network.config, kernel)):
        with pytest.raises(StepFailure, match="more than 3 steps between t=0 and t=10"):
            net.integrate((1.0, 1.0), 0.0, net.initial_state(), 10.0, 1e-10, 1e-12, 1e-3, max_steps=3)


def test_a_kernel_that_does_not_compile_stops_the_build_naming_it(tmp_path):
    source = tmp_path / "broken_kernel.c"
    source.write_text("int f(void) { return }\n")
    with pytest.raises(BuildError, match=r"compiling the kernel broken_kernel\.c with .* failed: "):
        compile_kernel(source, tmp_path / "broken_kernel.so")


def test_cpg_fmu_built_without_a_compiler_runs_the_same_equations(fmu_dir, tmp_path, monkeypatch, caplog):
    """Where no C compiler is found the FMU carries no kernel, says so while building, and
    integrates the same equations in numpy: the motoneurons' outputs agree to 1e-6 (the
    round-off, grown through the neurons switching on and off over 0.5 s, where steps can
    fall elsewhere; the tolerance is 1e-4)."""
    compiled, plain = built_with_and_without_kernel(FmuSpec("cpg", 7), fmu_dir, tmp_path, monkeypatch)
    assert "no C compiler" in caplog.text
    runs = []
    for fmu in (compiled, plain):
        system = System("cpg_only")
        system.add_component("cpg", fmu)
        system.set("cpg.tonic_left", 1.2)
        result = simulate(system, MasterSettings(stop_time=0.5, step=0.01))
        runs.append(np.column_stack([result[f"cpg.segment[{k}].left"] for k in range(1, 21)]))
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-6)
    assert runs[0].max() > 0.3

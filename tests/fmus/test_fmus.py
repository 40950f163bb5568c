"""Our FMUs as other tools see them: valid, honest about dependencies, self-contained."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import built_with_and_without_kernel, run_without_simuun
from conftest import fmu_instance as _instance
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from orchestrator import MasterSettings, System, simulate
from simuun.build import FmuSpec, build_fmu, build_swimmer_fmus


def _deps(path) -> dict[str, set[str]]:
    md = read_model_description(str(path))
    return {u.variable.name: {d.name for d in (u.dependencies or [])} for u in md.outputs}


def test_every_fmu_passes_fmpy_validation(swimmer7, torque_body7, tmp_path):
    paths = list(swimmer7.values()) + [torque_body7] + list(build_swimmer_fmus(3, tmp_path).values())
    for path in paths:
        assert validate_fmu(str(path)) == [], path.name


def test_body_declares_its_true_feedthrough(swimmer7, torque_body7):
    deps = _deps(swimmer7["body_chain"])
    angles = {f"joint[{i}].angle_ref" for i in range(1, 7)}
    rates = {f"joint[{i}].rate_ref" for i in range(1, 7)}
    assert deps["link[4].x"] == angles
    assert deps["link[4].vy"] == angles | rates
    assert deps["joint[2].angle"] == {"joint[2].angle_ref"}
    assert deps["com.x"] == set() and deps["angular_momentum"] == set()
    # the actuation torque realising the motion depends on the motion and every load
    assert {"link[3].fx", "link[7].torque", "joint[5].acceleration_ref"} <= deps["joint[1].torque"]
    # torque-driven joints: every output is a state, nothing is direct feedthrough
    assert all(not d for d in _deps(torque_body7).values())


def test_drag_and_gait_dependencies(swimmer7):
    drag = _deps(swimmer7["drag_model"])
    assert drag["link[2].fy"] == {"link[2].theta", "link[2].vx", "link[2].vy", "link[2].omega"}
    gait = _deps(swimmer7["gait"])
    assert gait["joint[3].angle"] == {"amplitude_in", "offset_in"}
    assert gait["phase"] == set()


def test_fmu_runs_from_its_own_resources_without_simuun(swimmer7, tmp_path):
    """A fresh interpreter that cannot import simuun's packages still runs each FMU."""
    paths = json.dumps({k: str(v) for k, v in swimmer7.items()})
    proc = run_without_simuun(
        f"""
import json, fmpy
out = {{}}
for name, path in {paths}.items():
    r = fmpy.simulate_fmu(path, stop_time=0.5, output_interval=0.1)
    out[name] = [len(r), len(r.dtype.names)]
print(json.dumps(out))
""",
        tmp_path,
    )
    shapes = json.loads(proc.stdout.strip().splitlines()[-1])
    assert shapes["gait"][0] == 6 and shapes["body_chain"][0] == 6 and shapes["drag_model"][0] == 6


def test_fmus_for_different_link_counts_share_one_process(swimmer7, tmp_path):
    """Gaits for 7 and 3 links, and two instances of one FMU, step side by side."""
    gait3 = build_fmu(FmuSpec("gait", 3), tmp_path / "g3")
    a, vr_a = _instance(swimmer7["gait"], tmp_path / "a", "a")
    b, vr_b = _instance(gait3, tmp_path / "b", "b")
    c, _ = _instance(swimmer7["gait"], tmp_path / "c", "c")
    for k in range(10):
        for fmu in (a, b, c):
            fmu.doStep(k * 0.01, 0.01)
    assert "joint[6].angle" in vr_a and "joint[3].angle" not in vr_b
    t = 0.1
    for fmu, vr, n in ((a, vr_a, 7), (b, vr_b, 3), (c, vr_a, 7)):
        got = fmu.getReal([vr[f"joint[{i}].angle"] for i in range(1, n)])
        expected = np.radians(30) * np.sin(2 * np.pi * t + np.arange(1, n) * 2 * np.pi / n)
        np.testing.assert_allclose(got, expected, atol=1e-12)
    for fmu in (a, b, c):
        fmu.terminate()
        fmu.freeInstance()


def test_body_state_is_saved_and_restored_whole(swimmer7, tmp_path):
    fmu, vr = _instance(swimmer7["body_chain"], tmp_path / "s", "s")
    refs = [vr[f"joint[{i}].{q}_ref"] for q in ("angle", "rate", "acceleration") for i in range(1, 7)]
    loads = [vr[f"link[{i}].fx"] for i in range(1, 8)]
    outputs = [vr[f"link[{i}].{q}"] for i in range(1, 8) for q in ("x", "y", "theta", "vx")]

    def run(t0, steps):
        for k in range(steps):
            t = t0 + 0.01 * k
            fmu.setReal(
                refs,
                list(
                    np.concatenate(
                        [
                            0.3 * np.sin(6 * t + np.arange(6)),
                            1.8 * np.cos(6 * t + np.arange(6)),
                            -10.8 * np.sin(6 * t + np.arange(6)),
                        ]
                    )
                ),
            )
            fmu.setReal(loads, [0.05 * np.cos(t)] * 7)
            fmu.doStep(t, 0.01)
        return np.array(fmu.getReal(outputs))

    run(0.0, 50)
    state = fmu.getFMUstate()
    first = run(0.5, 50)
    fmu.setFMUstate(state)
    again = run(0.5, 50)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first).max() > 1e-3  # the body did move
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()


def test_negative_mass_is_refused_by_the_fmu(swimmer7, tmp_path):
    """The error is logged at initialization and every step then fails."""
    from orchestrator.instance import LogBook, _callbacks

    md = read_model_description(str(swimmer7["body_chain"]))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(swimmer7["body_chain"]), str(tmp_path / "m")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="m",
    )
    log = LogBook()
    callbacks = _callbacks(log)
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([vr["link[3].mass"]], [-0.1])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert log.messages["m"][-1][0] == "error" and "link mass must be a positive number" in log.messages["m"][-1][1]
    fmu.exitInitializationMode()
    with pytest.raises(Exception, match="fmi2DoStep"):
        fmu.doStep(0.0, 0.01)
    fmu.freeInstance()


def test_torque_body_built_without_a_compiler_runs_the_same_equations(fmu_dir, tmp_path, monkeypatch):
    """The torque-driven body's RK4 steps go through its compiled kernel where the FMU
    carries one and through numpy where it was built without a C compiler: carrying its
    fluid, under spring-dampers and a joint torque, every output agrees to round-off."""
    compiled, plain = built_with_and_without_kernel(FmuSpec("body_chain", 4, "torque"), fmu_dir, tmp_path, monkeypatch)
    runs = []
    for fmu in (compiled, plain):
        system = System("body_only")
        system.add_component("body", fmu)
        for name, value in (
            ("environment", "fluid"),
            ("integrator", "rk4"),
            ("fixed_step", 0.005),
            ("joint[*].torque", 0.02),
            ("joint[2].torque", -0.03),
            ("joint[*].stiffness", 0.3),
            ("joint[*].damping", 0.005),
            ("link[1].fx", 0.01),
        ):
            system.set(f"body.{name}", value)
        result = simulate(system, MasterSettings(stop_time=1.0, step=0.01))
        runs.append(np.array(result.tolist()))
    np.testing.assert_allclose(runs[0], runs[1], rtol=1e-10, atol=1e-12)
    assert abs(runs[0][-1] - runs[0][0]).max() > 0.01  # it moved


def test_a_middle_point_without_the_step_end_inputs_is_refused(torque_body7):
    system = System("body_only")
    system.add_component("body", torque_body7)
    system.set("body.torque_midpoints", True)
    with pytest.raises(Exception, match="torque_midpoints needs torque_inputs_lead"):
        simulate(system, MasterSettings(stop_time=0.1, step=0.01))

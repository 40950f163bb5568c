"""The master's behaviour on real systems: results and their files, failures."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from fmpy.util import read_csv

from orchestrator.errors import SimulationError
from orchestrator.instance import RealBatch
from orchestrator.master import MasterSettings, simulate
from orchestrator.results import write_results
from orchestrator.system import System
from simuun.build import build_script_fmu, set_output_dependencies
from simuun.swimmers import Swimmer


def test_results_round_trip_through_fmpy_csv(fmu_dir, tmp_path):
    system = Swimmer(coupling="separate").system(fmu_dir)  # the drag model's outputs too
    result = simulate(
        system,
        MasterSettings(stop_time=1.0, step=0.01, output_interval=0.05),
        output=["body.link[*].x", "drag.link[4].fx", "gait.phase"],
    )
    assert result.dtype.names[:2] == ("time", "body.link[1].x")
    assert len(result.dtype.names) == 1 + 7 + 2
    np.testing.assert_allclose(result["time"], np.linspace(0, 1, 21), atol=1e-12)
    np.testing.assert_allclose(result["gait.phase"], 2 * np.pi * result["time"], atol=1e-9)
    back = read_csv(write_results(result, tmp_path / "r.csv"))
    assert back.dtype.names == result.dtype.names
    np.testing.assert_allclose(back["body.link[4].x"], result["body.link[4].x"], rtol=1e-12)


FAILING = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Real

class Fragile(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.y = t + h
        if t + h > 0.5 + 1e-9:
            self.y = float("nan") if self.mode == "nan" else self.y
            return self.mode == "nan"
        return True
"""


@pytest.mark.parametrize("mode", ["fail", "nan"])
def test_failing_component_stops_the_run_and_keeps_results(mode, tmp_path):
    fmu = build_script_fmu(FAILING.replace("self.mode", repr(mode)), tmp_path / mode)
    system = System("fragile")
    system.add_component("fragile", fmu)
    workdir = tmp_path / "work"
    workdir.mkdir()
    with pytest.raises(SimulationError) as info:
        simulate(system, MasterSettings(stop_time=1.0, step=0.1), workdir=workdir)
    assert list(workdir.iterdir()) == []  # the unpacked FMUs are gone, nothing else was written
    message = str(info.value)
    assert "'fragile'" in message
    assert ("fmi2DoStep at t=0.5" in message) if mode == "fail" else ("output 'y' is nan at t=0.6" in message)
    kept = info.value.result
    np.testing.assert_allclose(kept["time"], np.arange(6) * 0.1, atol=1e-12)
    np.testing.assert_allclose(kept["fragile.y"], kept["time"], atol=1e-12)


RAMPS = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Fmi2Variability, Real

class Ramps(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = [0.0] * 12
        self.nan_after = 100.0
        self.register_variable(Real("nan_after", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        for i in range(12):
            self.register_variable(Real(f"y[{i + 1}]", causality=Fmi2Causality.output,
                                        getter=lambda i=i: self.y[i]))

    def do_step(self, t, h):
        self.y = [(i + 1) * (t + h) for i in range(12)]
        if t + h > self.nan_after:
            self.y[1] = float("nan")
        return True
"""

HOLD = """
from pythonfmu import Fmi2Slave, Fmi2Causality, Real

class Hold(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.z = [0.0] * 12, [0.0] * 12
        for i in range(12):
            self.register_variable(Real(f"u[{i + 1}]", causality=Fmi2Causality.input,
                                        getter=lambda i=i: self.u[i],
                                        setter=lambda value, i=i: self.u.__setitem__(i, value)))
            self.register_variable(Real(f"z[{i + 1}]", causality=Fmi2Causality.output,
                                        getter=lambda i=i: self.z[i]))

    def do_step(self, t, h):
        self.z = list(self.u)
        return True
"""


@pytest.fixture(scope="module")
def ramps_and_hold(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wiring")
    ramps, hold = build_script_fmu(RAMPS, folder), build_script_fmu(HOLD, folder)
    set_output_dependencies(ramps, {f"y[{i}]": [] for i in range(1, 13)})
    set_output_dependencies(hold, {f"z[{i}]": [] for i in range(1, 13)})
    return ramps, hold


# which ramp feeds each input of the three holds: a bus (sent straight from the signals),
# a reversed one (gathered), and one output feeding two inputs next to a gap of ramp 5
FEEDS = {
    "bus": {i: i for i in range(1, 13)},
    "reversed": {i: 13 - i for i in range(1, 13)},
    "mixed": {i: 1 if i <= 2 else i + (i >= 5) for i in range(1, 12)} | {12: 5},
}


def wired(ramps, hold) -> System:
    s = System("wiring")
    s.add_component("first", ramps)
    s.add_component("second", ramps)
    for name, feeds in FEEDS.items():
        s.add_component(name, hold)
        for target, source in feeds.items():
            s.connect(f"second.y[{source}]", f"{name}.u[{target}]")
    return s


@pytest.mark.parametrize("options", [dict(), dict(algorithm="gauss-seidel"), dict(extrapolation="linear")])
def test_each_input_gets_the_value_of_its_own_source(ramps_and_hold, options):
    """Ramp k is k t; a hold's z[i] at t + h is what its u[i] held over the step: ramp k at
    t (Jacobi), at t + h (Gauss-Seidel: the holds step after the ramps), or its mean over
    the step (linear extrapolation, constant over the first step)."""
    h = 0.1
    r = simulate(wired(*ramps_and_hold), MasterSettings(stop_time=1.0, step=h, **options))
    t = r["time"][1:] - h
    held = {"jacobi": t, "gauss-seidel": t + h}.get(options.get("algorithm"), t)
    if options.get("extrapolation") == "linear":
        held = np.where(t > 0, t + h / 2, 0.0)
    for name, feeds in FEEDS.items():
        for target, source in feeds.items():
            np.testing.assert_allclose(
                r[f"{name}.z[{target}]"][1:], source * held, atol=1e-12, err_msg=f"{name}.u[{target}]"
            )


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_propagation_pass_reads_and_writes_only_what_changed(ramps_and_hold, monkeypatch, algorithm):
    """After Gauss-Seidel steps every component's outputs were read right after its step and
    its inputs written before it: the pass that makes the signals consistent again finds
    them current and makes no FMI call for them (Instance.version), where it read and
    wrote everything a second time. The values are those of each input's own source."""
    calls: Counter = Counter()
    for method in ("get", "send"):
        original = getattr(RealBatch, method)

        def counted(batch, original=original, method=method):
            calls[(batch.instance.name, method)] += 1
            return original(batch)

        monkeypatch.setattr(RealBatch, method, counted)
    s = System("counted")
    s.add_component("ramps", ramps_and_hold[0])
    s.add_component("held", ramps_and_hold[1])
    for i in range(1, 13):
        s.connect(f"ramps.y[{i}]", f"held.u[{i}]")
    steps, h = 10, 0.1
    r = simulate(s, MasterSettings(stop_time=steps * h, step=h, algorithm=algorithm))
    t = r["time"][1:] - h
    np.testing.assert_allclose(r["held.z[3]"][1:], 3 * (t + h if algorithm == "gauss-seidel" else t), atol=1e-12)
    # a write to the holds and a read of each component a step, after the initialization's
    initialization = 6
    for what in (("held", "send"), ("held", "get"), ("ramps", "get")):
        assert steps <= calls[what] <= steps + initialization, (what, calls[what])


def test_a_non_finite_output_is_named_among_the_outputs_read_together(ramps_and_hold):
    ramps, hold = ramps_and_hold
    system = wired(ramps, hold)
    system.set("second.nan_after", 0.55)
    with pytest.raises(SimulationError, match=r"component 'second' output 'y\[2\]' is nan at t=0\.6"):
        simulate(system, MasterSettings(stop_time=1.0, step=0.1))

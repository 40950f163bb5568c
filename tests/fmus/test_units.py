"""Units and descriptions on every variable, as other tools read them (fmpy's reader)."""

from __future__ import annotations

import math

import pytest
from fmpy import read_model_description

from fmus.slave import ArraySlave
from simuun.build import build_fmus
from simuun.centering import Centering
from simuun.swimmers import CpgSwimmer, Swimmer

# SI exponents (kg, m, s, rad) of the units the issue names, written out by hand
EXPECTED = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "kg/m": {"kg": 1, "m": -1},
}


@pytest.fixture(scope="module")
def every_kind(fmu_dir):
    return {spec.model_identifier: path for spec, path in build_fmus(4, fmu_dir).items()}


def test_every_variable_has_a_description_and_every_real_a_defined_unit(every_kind):
    seen = set()
    for name, path in every_kind.items():
        md = read_model_description(str(path))
        defined = {u.name: u for u in md.unitDefinitions}
        for v in md.modelVariables:
            assert v.description, (name, v.name)
            if v.type == "Real":
                assert v.unit in defined, (name, v.name, v.unit)
                seen.add(v.unit)
        for unit, exponents in EXPECTED.items():
            if unit in defined:
                base = defined[unit].baseUnit
                got = {k: getattr(base, k) for k in ("kg", "m", "s", "rad") if getattr(base, k)}
                assert got == exponents, (name, unit, got)
    assert set(EXPECTED) <= seen


def test_units_name_the_quantities(every_kind):
    units = {
        (name, v.name): v.unit
        for name, path in every_kind.items()
        for v in read_model_description(str(path)).modelVariables
    }
    assert units[("BodyChain4Prescribed", "link[2].vx")] == "m/s"
    assert units[("BodyChain4Prescribed", "link[2].omega")] == "rad/s"
    assert units[("BodyChain4Torque", "joint[1].torque")] == "N.m"
    assert units[("DragModel4", "link[3].fy")] == "N"
    assert units[("DragModel4", "lambda_n")] == "kg/m"
    assert units[("Gait4", "frequency")] == "Hz"
    assert units[("Sensors4L1x2", "sensor[2].left")] == "m"
    assert units[("Centering2", "S")] == "1/m"
    assert units[("Cpg4", "segment[3].left")] == "1"  # neural activity is dimensionless


@pytest.mark.parametrize("name", ["swimmer", "cpg swimmer", "centering, CPG", "centering, explicit gait"])
def test_every_connection_joins_variables_of_one_unit(name, fmu_dir):
    """A mis-declared unit shows up where the wiring of the report's systems joins two FMUs."""
    system = {
        "swimmer": lambda: Swimmer().system(fmu_dir),
        "cpg swimmer": lambda: CpgSwimmer().system(fmu_dir),
        "centering, CPG": lambda: Centering(walls="corridor").system(fmu_dir),
        "centering, explicit gait": lambda: Centering(walls="corridor", control="explicit", drift=0.0).system(fmu_dir),
    }[name]()
    assert system.connections
    for c in system.connections:
        source = system.components[c.source].model.variables[c.source_var]
        target = system.components[c.target].model.variables[c.target_var]
        assert source.unit and source.unit == target.unit, str(c)


def test_a_unit_that_is_not_defined_or_not_on_a_real_is_refused():
    class Probe(ArraySlave):
        unit, start = "furlong", 0.0

        def declare_variables(self) -> None:
            self.declare("x", "parameter", self.start, "x", unit=self.unit)

    with pytest.raises(ValueError, match=r"x: unit 'furlong' is not one of 1, m, m/s"):
        Probe(instance_name="probe")
    Probe.unit, Probe.start = "m", 3
    with pytest.raises(ValueError, match=r"x: unit 'm' given to a variable that is not Real"):
        Probe(instance_name="probe")
    Probe.start = math.pi
    assert Probe(instance_name="probe").units() == {"x": "m"}

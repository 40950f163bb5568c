"""FMU copies inside a written .ssp start from the system's values, where FMI allows it.

Read back with fmpy (an independent reader): the copies' start values, the SSD's bindings,
and what the FMU itself starts from when a tool sets nothing.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from conftest import fmu_instance
from fmpy import read_model_description
from fmpy.ssp.ssd import read_ssd

from orchestrator import System, starts, write_ssp
from orchestrator.archive import parse_xml
from orchestrator.errors import SSPError
from simuun.build import build_script_fmu
from simuun.swimmers import Swimmer

PLAIN = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

class PlainGain(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 2.0
        self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability="tunable"))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, t, h):
        self.y = self.k
        return True
"""


def _member_md(ssp, member: str, folder):
    """The model description of an FMU stored in an .ssp, read by fmpy."""
    path = folder / member.replace("/", "_")
    path.write_bytes(zipfile.ZipFile(ssp).read(member))
    return path, read_model_description(str(path))


@pytest.fixture(scope="module")
def written(tmp_path_factory, fmu_dir):
    folder = tmp_path_factory.mktemp("starts")
    system = Swimmer(amplitude=0.7, lambda_n=8.0, distributed_drag=True, coupling="separate").system(fmu_dir)
    system.set("body.link[3].fx", 0.02)  # an input's start value
    system.set("drag.link[2].scale_n", 1.5)
    return system, write_ssp(system, folder / "s.ssp", {"stop_time": 1.0}), folder


def test_copies_start_from_the_bound_values_and_the_bindings_say_the_same(written):
    system, ssp, folder = written
    ssd = read_ssd(str(ssp))
    for element in ssd.system.elements:
        bound = {p.name: p.value for b in element.parameterBindings for s in b.parameterValues for p in s.parameters}
        _, md = _member_md(ssp, element.source, folder)
        start = {v.name: v.start for v in md.modelVariables}
        assert bound and set(bound) == set(system.components[element.name].values)
        for name, value in bound.items():
            assert start[name] == value, (element.name, name)
    drag = {v.name: v for v in _member_md(ssp, "resources/drag.fmu", folder)[1].modelVariables}
    assert float(drag["lambda_n"].start) == 8.0 and drag["distributed"].start == "true"
    assert float(drag["link[2].scale_n"].start) == 1.5 and float(drag["link[1].scale_n"].start) == 1.0
    assert drag["link[2].fx"].start is None  # outputs have no start and get none


def test_the_copy_runs_from_its_start_values_when_a_tool_sets_nothing(written, tmp_path):
    """fmpy's FMU2Slave with no setReal: the FMU reads the start values of its own file."""
    system, ssp, folder = written
    path, md = _member_md(ssp, "resources/body.fmu", folder)
    assert md.guid == system.components["body"].model.guid  # the same model, other starts
    fmu, vr = fmu_instance(path, tmp_path / "body", "body")
    fmu.doStep(0.0, 0.01)
    (vx,) = fmu.getReal([vr["com.vx"]])
    fmu.terminate()
    fmu.freeInstance()
    # a straight body at rest with a 0.02 N push on link 3 and no drag: dv = F h / M
    assert vx == pytest.approx(0.02 * 0.01 / 0.7, rel=1e-6)


def test_an_fmu_that_does_not_read_its_own_start_values_is_stored_as_it_is(tmp_path):
    """FMI 2.0 warns that an FMU's code holds its start values too: rewriting those of an
    FMU from another tool would make its file disagree with its binary."""
    fmu = build_script_fmu(PLAIN, tmp_path / "plain")
    system = System("plain")
    system.add_component("gain", fmu)
    system.set("gain.k", 5.0)
    ssp = write_ssp(system, tmp_path / "plain.ssp")
    assert zipfile.ZipFile(ssp).read("resources/gain.fmu") == fmu.read_bytes()


def test_only_variables_fmi_lets_one_start_are_changed():
    root = parse_xml(
        b"""<fmiModelDescription><ModelVariables>
      <ScalarVariable name="p" causality="parameter" variability="fixed"><Real start="1"/></ScalarVariable>
      <ScalarVariable name="c" causality="parameter" variability="constant"><Real start="1"/></ScalarVariable>
      <ScalarVariable name="q" causality="calculatedParameter" variability="fixed"><Real/></ScalarVariable>
      <ScalarVariable name="u" causality="input"><Integer start="1"/></ScalarVariable>
      <ScalarVariable name="y" causality="output" initial="calculated"><Real/></ScalarVariable>
    </ModelVariables></fmiModelDescription>""",
        "test",
    )
    changed = starts.set_start_values(root, {n: "7" for n in "pcquy"})
    assert changed == ["p", "u"]
    values = {v.get("name"): v[0].get("start") for v in root.iterfind("ModelVariables/ScalarVariable")}
    assert values == {"p": "7", "c": "1", "q": None, "u": "7", "y": None}


def test_an_fmu_claiming_more_than_the_unpacking_limit_is_refused(written, tmp_path, monkeypatch):
    system, _, _ = written
    monkeypatch.setattr(starts, "MAX_UNPACKED_BYTES", 1000)
    with pytest.raises(SSPError, match=r"component 'gait': .*Gait7.fmu: its members hold more than 1000 bytes"):
        write_ssp(system, tmp_path / "big.ssp")
    assert not list(tmp_path.iterdir())  # nothing half-written left


def test_a_copy_changes_the_start_values_and_nothing_else(written, tmp_path):
    """Every other member byte for byte; special numbers in their xs:double form."""
    system, _, _ = written
    gait = system.components["gait"].fmu
    copy = tmp_path / "gait.fmu"
    assert starts.copy_with_start_values(gait, {"frequency": "INF", "offset": "-0.25"}, copy)
    md = read_model_description(str(copy))
    start = {v.name: v.start for v in md.modelVariables}
    assert start["frequency"] == "INF" and start["offset"] == "-0.25"
    with zipfile.ZipFile(gait) as a, zipfile.ZipFile(copy) as b:
        assert sorted(a.namelist()) == sorted(b.namelist())
        for name in a.namelist():
            if name != "modelDescription.xml":
                assert a.read(name) == b.read(name), name
    assert np.isinf(float(start["frequency"]))

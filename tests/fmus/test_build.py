"""The builder: an FMU carries exactly its own kind's code, under names no other FMU shares,
and each output's dependencies as its adapter declares them."""

from __future__ import annotations

import inspect
import json
import math
import zipfile
from pathlib import Path

import pytest
from conftest import fmu_instance, run_without_simuun

from fmus.slave import ArraySlave
from simuun.build import BuildError, FmuSpec, build_fmu, build_script_fmu, source_hash

SPECS = (
    FmuSpec("body_chain", 7),
    FmuSpec("drag_model", 7),
    FmuSpec("friction", 7),
    FmuSpec("gait", 7),
    FmuSpec("cpg", 7),
    FmuSpec("sensors", 7, sensors=(1, 1)),
    FmuSpec("centering", 7, sensors=(1, 1)),
)
CPG_FOLDER = ("gait", "cpg", "centering")  # the kinds whose adapters share fmus/cpg/


@pytest.fixture(scope="module")
def one_of_each(fmu_dir) -> dict[str, Path]:
    return {spec.kind: build_fmu(spec, fmu_dir) for spec in SPECS}


def _carried(fmu: Path) -> tuple[str, set[str]]:
    """The FMU's private package and the files in it, relative to the package."""
    names = [
        n.removeprefix("resources/")
        for n in zipfile.ZipFile(fmu).namelist()
        if n.startswith("resources/simuun_fmus_") and not n.endswith("/")
    ]
    packages = {n.split("/", 1)[0] for n in names}
    assert len(packages) == 1, packages
    return packages.pop(), {n.split("/", 1)[1] for n in names}


def test_an_fmu_carries_its_own_adapter_and_no_other_kind_s(one_of_each):
    for kind, fmu in one_of_each.items():
        _, files = _carried(fmu)
        assert {Path(f).name for f in files if f.endswith("_slave.py")} == {f"{kind}_slave.py"}, kind
        assert {"__init__.py", "slave.py", "integrate.py", "workarounds.py"} <= files
    for kind in CPG_FOLDER:  # and the whole physics of its folder
        assert {"cpg/gait.py", "cpg/neural.py", "cpg/centering.py"} <= _carried(one_of_each[kind])[1]
    assert "sensors/layouts/corridor.json" in _carried(one_of_each["sensors"])[1]
    for kind in ("drag_model", "friction"):  # one folder, two environments
        assert {"drag_model/forces.py", "drag_model/friction.py"} <= _carried(one_of_each[kind])[1]
    # the body carries the environments' physics (not their adapters), to evaluate them itself
    body = _carried(one_of_each["body_chain"])[1]
    assert {"body_chain/environment.py", "drag_model/friction.py", "drag_model/forces.py"} <= body
    assert not {"drag_model/drag_model_slave.py", "drag_model/friction_slave.py"} & body


def test_kinds_of_one_folder_get_their_own_package_names(one_of_each):
    packages = {kind: _carried(one_of_each[kind])[0] for kind in CPG_FOLDER}
    assert len(set(packages.values())) == len(CPG_FOLDER)
    for kind, package in packages.items():  # named after what it carries, not after the kind
        assert package == f"simuun_fmus_{source_hash(kind)}"
    script = zipfile.ZipFile(one_of_each["gait"]).read("resources/slavemodule.txt").decode().strip()
    assert script == f"simuun_gait7_{source_hash('gait')}"


def test_kinds_of_one_folder_run_side_by_side_after_the_first_s_folder_is_gone(tmp_path):
    """A fresh interpreter loads a gait FMU from a folder deleted next, then a centering
    FMU from fmus/cpg/ too: the second imports none of the first's (vanished) modules."""
    gait = build_fmu(FmuSpec("gait", 7), tmp_path / "gait")
    centering = build_fmu(FmuSpec("centering", 7, sensors=(1, 1)), tmp_path / "centering")
    proc = run_without_simuun(
        inspect.getsource(fmu_instance)
        + f"""
import json, shutil, tempfile
first = tempfile.mkdtemp()
gait, vr_g = fmu_instance({str(gait)!r}, first, "gait")
shutil.rmtree(first)   # the gait's modules stay loaded, their files are gone
centering, vr_c = fmu_instance({str(centering)!r}, {str(tmp_path / "second")!r}, "centering",
                               {{"sensor[1].left": 0.5, "sensor[2].left": 0.5}})
for k in range(10):
    for fmu in (gait, centering):
        fmu.doStep(0.01 * k, 0.01)
print(json.dumps([gait.getReal([vr_g["joint[1].angle"]])[0],
                  centering.getReal([vr_c["tonic_left"], vr_c["tonic_right"]])]))
for fmu in (gait, centering):
    fmu.terminate()
    fmu.freeInstance()
""",
        tmp_path,
    )
    angle, (left, right) = json.loads(proc.stdout.strip().splitlines()[-1])
    assert angle == pytest.approx(math.radians(30) * math.sin(2 * math.pi * (0.1 + 1 / 7)), abs=1e-12)
    assert left < 1 < right  # the left walls are nearer: the right side is driven harder (eq. 4)


def _probe(causality: str, depends_on: tuple[str, ...]) -> ArraySlave:
    """A slave with one parameter and one input, then ``y`` declared with ``depends_on``."""

    class Probe(ArraySlave):
        def declare_variables(self) -> None:
            self.declare("gain", "parameter", 1.0)
            self.declare("u", "input", 0.0)
            self.declare("y", causality, 0.0, depends_on=depends_on)
            self.declare("z", "output", 0.0)

    return Probe(instance_name="probe")


def test_an_output_s_dependencies_are_those_declared_with_it():
    assert _probe("output", ("u",)).output_dependencies() == {"y": ["u"], "z": []}


@pytest.mark.parametrize(
    "causality, depends_on, message",
    [
        ("output", ("gain",), r"y depends on \['gain'\], which are not inputs declared before it"),
        ("output", ("w",), r"y depends on \['w'\], which are not inputs"),
        ("input", ("u",), r"y: only outputs depend on inputs \(causality 'input'\)"),
    ],
)
def test_a_dependency_that_is_no_declared_input_is_refused(causality, depends_on, message):
    with pytest.raises(ValueError, match=message):
        _probe(causality, depends_on)


MISDECLARED = """
from fmus.slave import ArraySlave

class Misdeclared(ArraySlave):
    def declare_variables(self):
        self.declare("gain", "parameter", 1.0)
        self.declare("y", "output", 0.0, depends_on=["gain"])
"""


def test_a_refused_dependency_stops_the_build(tmp_path):
    with pytest.raises(BuildError, match=r"y depends on \['gain'\], which are not inputs declared before it"):
        build_script_fmu(MISDECLARED, tmp_path)

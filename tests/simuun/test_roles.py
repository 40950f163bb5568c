"""Which component plays which part: recorded by the builders, kept by SSP files, checked
when read, and the only thing the metrics go by (not the components' names)."""

from __future__ import annotations

import math

import pytest

from orchestrator import MasterSettings, System, read_system, simulate, write_ssp
from orchestrator.errors import SimuunError
from simuun import calibration
from simuun.build import build_swimmer_fmus
from simuun.centering import Centering
from simuun.metrics import swimming_metrics
from simuun.roles import ROLES, Roles
from simuun.swimmers import CpgSwimmer, Swimmer

RUN = MasterSettings(stop_time=3.0, step=0.01)


def test_builders_record_the_roles_of_their_components(fmu_dir):
    assert Roles.of(Swimmer().system(fmu_dir)) == Roles(body="body", links=7, gait="gait", actuators="body")
    assert Roles.of(CpgSwimmer(n_links=5).system(fmu_dir)) == Roles(
        body="body", links=5, cpg="cpg", segments=20, actuators="body"
    )
    centering = Roles.of(Centering(walls="corridor", stop_time=10.0).system(fmu_dir))
    assert centering == Roles(
        body="body",
        links=7,
        cpg="cpg",
        segments=20,
        sensors="sensors",
        pairs=2,
        controller="centering",
        actuators="body",
    )


def test_roles_survive_an_ssp_file(fmu_dir, tmp_path):
    system = Centering(walls="corridor", stop_time=10.0).system(fmu_dir)
    read, _ = read_system(write_ssp(system, tmp_path / "c.ssp"), tmp_path / "unpacked")
    assert Roles.of(read) == Roles.of(system)


def test_metrics_follow_the_roles_not_the_names(fmu_dir):
    """The default swimmer wired by hand under other names swims at the same U."""
    fmus = build_swimmer_fmus(7, fmu_dir)
    system = System("renamed")
    system.add_component("wave", fmus["gait"])
    system.add_component("snake", fmus["body_chain"])
    system.add_component("water", fmus["drag_model"])
    for q in ("angle", "rate", "acceleration"):
        system.connect(f"wave.joint[*].{q}", f"snake.joint[*].{q}_ref")
    for q in ("theta", "vx", "vy", "omega"):
        system.connect(f"snake.link[*].{q}", f"water.link[*].{q}")
    for q in ("fx", "fy", "torque"):
        system.connect(f"water.link[*].{q}", f"snake.link[*].{q}")
    with pytest.raises(SimuunError, match="records no roles"):
        swimming_metrics(simulate(system, RUN), system)
    Roles(body="snake", links=7, gait="wave").record(system)
    reference = Swimmer(coupling="separate").system(fmu_dir)
    assert swimming_metrics(simulate(system, RUN), system).U == pytest.approx(
        swimming_metrics(simulate(reference, RUN), reference).U, rel=1e-12
    )


@pytest.mark.parametrize(
    "annotation, fragment",
    [
        ({"body": "body"}, "needs a body and its number of links"),
        ({"body": "nobody", "links": "7"}, "body 'nobody' is not a component"),
        ({"body": "body", "links": "seven"}, "links must be a whole number, got 'seven'"),
        ({"body": "body", "links": "1"}, "links must be between 2 and 10000, got 1"),
        ({"body": "body", "links": "7", "tail": "drag"}, "unknown role 'tail'"),
    ],
)
def test_a_malformed_roles_annotation_is_refused_in_one_line(fmu_dir, annotation, fragment):
    system = Swimmer().system(fmu_dir)
    system.annotations[ROLES] = annotation
    with pytest.raises(SimuunError, match=fragment):
        Roles.of(system)


def test_building_only_wires_and_the_drift_is_a_step_of_its_own(fmu_dir, monkeypatch):
    """The explicit gait's drift is measured by calibrated() (once, cached), never by system()."""
    setup = Centering(walls="corridor", control="explicit", stop_time=10.0, amplitude=math.radians(30))
    with pytest.raises(SimuunError, match="drift is not measured"):
        setup.system(fmu_dir)
    calibrated = setup.calibrated(fmu_dir)
    assert -1.0 < calibrated.drift < -0.3  # about -38 degrees for the report's body

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated")

    monkeypatch.setattr(calibration, "simulate", no_simulation)
    assert setup.calibrated(fmu_dir).drift == calibrated.drift  # the cached measurement
    system = calibrated.system(fmu_dir)  # wiring only
    x, y, heading = calibrated.start_pose()
    assert system.get("body.heading0") == pytest.approx(heading - calibrated.drift)

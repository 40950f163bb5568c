"""The co-simulated crawler (``simuun crawl``) against an independent monolithic integration
of the same equations (:mod:`simuun.monolithic`), and the body's embedded ground friction."""

from __future__ import annotations

import subprocess
import sys
import time
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from fmus.drag_model.friction import GroundFriction
from orchestrator import MasterSettings, System, simulate
from simuun.build import FmuSpec, build_fmu
from simuun.cli import main
from simuun.crawlers import Crawler
from simuun.metrics import swimming_metrics
from simuun.monolithic import crawler_reference_metrics

STOP = 3.0  # s: the last half holds one whole wave period
CASES = {
    "anisotropic (defaults)": GroundFriction(),
    "isotropic": GroundFriction(mu_t_forward=0.4, mu_t_backward=0.4, mu_n=0.4),
}


@pytest.fixture(scope="module")
def crawls(fmu_dir) -> dict[str, tuple[float, float, float]]:
    """Per case: U co-simulated, U monolithic, x real time of the co-simulation."""
    out = {}
    for name, law in CASES.items():
        crawler = Crawler(friction=law)
        system = crawler.system(fmu_dir)
        settings = replace(crawler.settings(), stop_time=STOP)
        simulate(system, replace(settings, stop_time=0.05))  # unpacked and warm, as in a long run
        start = time.perf_counter()
        result = simulate(system, settings)
        wall = time.perf_counter() - start
        out[name] = (
            swimming_metrics(result, system).U,
            crawler_reference_metrics(crawler, STOP, rtol=1e-6).U,
            STOP / wall,
        )
    return out


@pytest.mark.parametrize("name", CASES)
def test_crawl_matches_the_monolithic_integration_within_1_percent(name, crawls):
    u, u_ref, _ = crawls[name]
    assert abs(u_ref) > 0.01  # it crawls
    assert u == pytest.approx(u_ref, rel=0.01)


def test_direction_dependent_friction_changes_the_crawl(crawls):
    """Anisotropy of the coefficients, the report's steering of the direction of motion."""
    u_aniso, u_iso = crawls["anisotropic (defaults)"][1], crawls["isotropic"][1]
    assert abs(u_aniso - u_iso) > 0.2 * abs(u_iso)


@pytest.mark.parametrize("actuation", ["prescribed", "torque"])
def test_the_body_adds_its_external_force_inputs_to_the_embedded_friction(fmu_dir, actuation):
    """A straight body pushed head-first by 0.4 N per link against Coulomb (muC_T+ W =
    0.0981 N) and viscous friction (c_T = 2 N s/m) slides at (0.4 - 0.0981) / 2 m/s, reached
    with the time constant m / c_T = 0.05 s; pushed tail-first, muC_T- = 0.2 holds it."""
    s = System("pushed")
    s.add_component("body", build_fmu(FmuSpec("body_chain", 3, actuation), fmu_dir))
    for name, value in (
        ("environment", "friction"),
        ("integrator", "ros34pw2"),
        ("friction.viscous_t", 2.0),
        ("link[*].fx", 0.4),
    ):
        s.set(f"body.{name}", value)
    settings = MasterSettings(stop_time=1.0, step=0.01)
    result = simulate(s, settings)
    expected = (0.4 - 0.1 * 0.1 * 9.81) / 2
    assert result["body.com.vx"][-1] == pytest.approx(expected, rel=1e-4)
    assert abs(result["body.com.vy"][-1]) < 1e-9
    s.set("body.link[*].fx", -0.4)
    result = simulate(s, settings)
    assert result["body.com.vx"][-1] == pytest.approx(-(0.4 - 0.2 * 0.1 * 9.81) / 2, rel=1e-4)


def test_simuun_crawl_refuses_bad_coefficients_in_one_line(fmu_dir, tmp_path, capsys):
    """(Its figures: tests/simuun/test_sweeps.py, against a sweep of it.)"""
    for option, value, message in (
        ("--mu-n", "-0.1", "--mu-n must be a non-negative number, got -0.1"),
        ("--regularisation-velocity", "0", "--regularisation-velocity must be positive"),
        ("--coupling", "loose", "argument --coupling: invalid choice: 'loose'"),
    ):
        code = main(["crawl", option, value, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "d.csv")])
        err = capsys.readouterr().err.strip()
        assert code != 0 and message in err and len(err.splitlines()) == 1, err


def test_the_grounded_body_expands_the_joint_motion_to_fifth_order(fmu_dir, tmp_path):
    """Given at each communication point the angle, rate and acceleration of a quintic joint
    motion, the body with its embedded friction reaches the quintic's angle at the step's
    end to rounding once it has two points for the quintic through them (a second-order
    expansion misses by h^3 phi'''(0)/6 + h^4 phi''''/24 + h^5 phi'''''/120, 8e-6 rad here;
    a quartic from the rates and accelerations before alone would miss by a multiple of
    h^5 phi'''''), and a restored state carries that history."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = build_fmu(FmuSpec("body_chain", 3, "prescribed"), fmu_dir)
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path), str(tmp_path / "b")),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="b",
    )
    fmu.instantiate()
    fmu.setString([vr["environment"]], ["friction"])
    fmu.setString([vr["integrator"]], ["ros34pw2"])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    jerk, snap, crackle = np.array([3.0, -2.0]), np.array([4.0, 5.0]), np.array([6.0, -3.0])  # at t = 0; constant
    refs = [vr[f"joint[{i}].{q}_ref"] for q in ("angle", "rate", "acceleration") for i in (1, 2)]
    angles = [vr[f"joint[{i}].angle"] for i in (1, 2)]
    h = 0.025

    def quintic(t: float) -> np.ndarray:
        return np.concatenate(
            (
                0.1 + 0.5 * t + jerk * t**3 / 6 + snap * t**4 / 24 + crackle * t**5 / 120,
                0.5 + jerk * t**2 / 2 + snap * t**3 / 6 + crackle * t**4 / 24,
                jerk * t + snap * t**2 / 2 + crackle * t**3 / 6,
            )
        )

    def step(k: int) -> np.ndarray:
        fmu.setReal(refs, list(quintic(k * h)))
        fmu.doStep(k * h, h)
        return np.array(fmu.getReal(angles)) - quintic((k + 1) * h)[:2]

    # no history: the second-order expansion
    assert np.abs(step(0)).max() == pytest.approx(h**3 * 3.0 / 6 + h**4 * 4.0 / 24 + h**5 * 6.0 / 120, rel=1e-6)
    state = fmu.getFMUstate()
    later = [step(k) for k in range(1, 6)]
    assert np.abs(later).max() < 1e-12
    fmu.setFMUstate(state)
    assert np.abs(step(1)).max() < 1e-12
    fmu.freeFMUstate(state)
    fmu.terminate()
    fmu.freeInstance()


def test_the_crawler_built_without_a_compiler_takes_the_same_steps(fmu_dir, tmp_path):
    """The grounded body's ROS34PW2 steps go through its compiled kernel (grounded_kernel.c)
    where the FMU carries one and through Python where it was built without a C compiler
    (run in a process of its own: FMUs of one kind share their modules within a process).
    Over 0.4 s of simuun crawl's default the outputs agree to round-off for the first
    communication steps, and then, as the steps' rounding differs (C's Horner sums, numpy's
    products), to the tolerances' order: within 0.2 % of each output's range."""
    crawler = Crawler()
    settings = replace(crawler.settings(), stop_time=0.4)
    compiled = simulate(crawler.system(fmu_dir), settings)
    code = f"""
from dataclasses import replace
from pathlib import Path
from unittest import mock
import numpy as np
from orchestrator import simulate
from simuun.crawlers import Crawler
mock.patch("simuun.build.c_compiler", lambda: None).start()
crawler = Crawler()
result = simulate(crawler.system(Path({str(tmp_path)!r})), replace(crawler.settings(), stop_time=0.4))
np.save({str(tmp_path / "plain.npy")!r}, np.array(result.tolist()))
"""
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)
    fmus = list(tmp_path.glob("*.fmu"))
    assert fmus and not any(name.endswith("_kernel.so") for fmu in fmus for name in zipfile.ZipFile(fmu).namelist())
    got, plain = np.array(compiled.tolist()), np.load(tmp_path / "plain.npy")
    scale = np.abs(plain).max(axis=0) + 1e-12
    assert np.all(np.abs(got - plain)[:4] <= 1e-9 * scale)
    assert np.all(np.abs(got - plain) <= 2e-3 * scale)
    assert abs(compiled["body.com.x"][-1] - compiled["body.com.x"][0]) > 1e-3  # it crawled


def test_a_crawler_after_a_swimmer_in_one_process_keeps_its_compiled_steps(fmu_dir, tmp_path):
    """FMUs of one kind share their modules within a process, and a run removes the resources
    it unpacked: a crawler run after a swimmer (twice, as a benchmark warms up) must still
    find the body's compiled kernel (loaded with the module), so it takes the very steps of a
    crawler run alone."""

    def crawl(after_a_swimmer: bool) -> np.ndarray:
        swim = (
            "from simuun.swimmers import Swimmer\n"
            f"sw = Swimmer(); simulate(sw.system(Path({str(fmu_dir)!r})), replace(sw.settings(), stop_time=0.1))\n"
        )
        out = tmp_path / f"crawl_{after_a_swimmer}.npy"
        code = (
            "from dataclasses import replace\nfrom pathlib import Path\nimport numpy as np\n"
            "from orchestrator import simulate\nfrom simuun.crawlers import Crawler\n"
            + (swim if after_a_swimmer else "")
            + f"c = Crawler(); s = c.system(Path({str(fmu_dir)!r}))\n"
            "simulate(s, replace(c.settings(), stop_time=0.1))\n"  # a first run, its resources removed after it
            "r = simulate(s, replace(c.settings(), stop_time=0.4))\n"
            f"np.save({str(out)!r}, np.array(r.tolist()))\n"
        )
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)
        return np.load(out)

    np.testing.assert_array_equal(crawl(True), crawl(False))

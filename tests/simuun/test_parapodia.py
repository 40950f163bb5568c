"""The swimmer with parapodia (report sections 2.1, 3.1; Fig. 3-f) through its FMUs: the
co-simulation against an independent tight-tolerance integration of the same equations,
the stroke the gait FMU sends, conservation without a fluid, the pedundulatory effect of
the stroke's phase on the rough body, and the command line's options and errors."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmus.body_chain.dynamics import link_inertia
from fmus.body_chain.parapodia import ParapodialChain
from fmus.cpg.gait import joint_motion, stroke_motion
from fmus.drag_model.forces import point_drag
from fmus.drag_model.friction import GroundFriction
from orchestrator import read_system, write_ssp
from orchestrator.errors import SimuunError
from simuun.cli import main
from simuun.crawlers import Crawler
from simuun.figures import plot_trajectories
from simuun.metrics import appendage_segments, swimming_metrics
from simuun.roles import ROLES, Roles
from simuun.swimmers import CpgSwimmer, Swimmer

# the rough, polychaete-like body (lambda_T 10, lambda_N 1) with a pair on every link
ROUGH = Swimmer(lambda_t=10.0, lambda_n=1.0, parapodia=tuple(range(1, 8)))
STOP = 6.0


def run(swimmer: Swimmer, fmu_dir, stop_time: float = STOP):
    done = swimmer.run(stop_time, fmu_dir=fmu_dir)
    return done.system, done.result


@pytest.fixture(scope="module")
def rough_runs(fmu_dir):
    """The metrics of the rough body with its appendages held still and stroking at three
    phases, and the run at 45 degrees."""
    cases = {
        "held": replace(ROUGH, stroke_amplitude=0.0),
        "45": replace(ROUGH, stroke_phase=math.radians(45)),
        "135": replace(ROUGH, stroke_phase=math.radians(135)),
        "225": replace(ROUGH, stroke_phase=math.radians(225)),
    }
    out = {}
    for name, swimmer in cases.items():
        system, result = run(swimmer, fmu_dir)
        out[name] = swimming_metrics(result, system)
        if name == "45":
            out["result"] = result
    return out


def reference(model: Swimmer | Crawler, stop_time: float) -> np.ndarray:
    """Centre of mass at ``stop_time`` from one tight-tolerance integration of the body, the
    body wave and stroke (eq. 3 and the stroke law) and eq. 1 on links and appendages, or
    the crawler's ground friction on them."""
    swimmer = model.resolved()
    n, k = swimmer.n_links, 2 * len(swimmer.parapodia)
    mass, length = np.full(n, swimmer.link_mass), np.full(n, swimmer.link_length)
    chain = ParapodialChain(
        mass,
        length,
        link_inertia(mass, length, np.zeros(n)),
        np.zeros(n),
        swimmer.parapodia,
        np.full(k, swimmer.parapodium_mass),
        np.full(k, swimmer.parapodium_length),
        np.full(k, swimmer.parapodium_width),
    )
    friction = swimmer.friction if isinstance(swimmer, Crawler) else None

    def environment(heading, velocity):
        if friction is None:
            lambda_t = np.concatenate((np.full(n, swimmer.lambda_t), np.full(k, swimmer.parapodium_lambda_t)))
            lambda_n = np.concatenate((np.full(n, swimmer.lambda_n), np.full(k, swimmer.parapodium_lambda_n)))
            return point_drag(heading, velocity, lambda_t, lambda_n)
        return friction.forces(heading, velocity, chain.mass)

    def rhs(t, y):
        phase = 2 * np.pi * swimmer.frequency * t
        body = joint_motion(phase, np.full(n - 1, swimmer.amplitude), swimmer.frequency, swimmer.phase_lag, 0.0)
        stroke = stroke_motion(
            phase,
            swimmer.parapodia,
            swimmer.stroke_amplitude,
            swimmer.frequency,
            swimmer.phase_lag,
            swimmer.stroke_phase,
        )
        sigma, rate = np.concatenate((body[0], stroke[0])), np.concatenate((body[1], stroke[1]))
        theta, omega, _ = chain.prescribed_rates(y[2], y[5], sigma, rate)
        force = environment(chain.axis_headings(theta), chain.velocities(y[3:5], theta, omega))
        return chain.prescribed_rhs(y, sigma, rate, force, np.zeros(n + k))

    if friction is None:
        return solve_ivp(rhs, (0, stop_time), np.zeros(6), rtol=1e-9, atol=1e-12).y[:2, -1]
    return solve_ivp(rhs, (0, stop_time), np.zeros(6), method="LSODA", rtol=1e-7, atol=1e-10).y[:2, -1]  # stiff


@pytest.mark.parametrize("coupling, divisor", [("separate", 2), ("embedded", 4)])
def test_cosimulation_matches_an_independent_integration(fmu_dir, coupling, divisor):
    """Wiring, numbering and master: the co-simulated centre of mass after 4 s agrees with
    the monolithic integration to 0.2 % of the distance swum, the drag model beside the body
    at half simuun swim's step (0.0125 s; the coupling error is second order: 0.4 % at
    0.025 s, 0.1 % at 0.0125 s), the body carrying the drag on links and appendages at a
    quarter of its own (1/24 s: 0.08 %; 0.7 % at 1/12 s and 6 % at 1/6 s, the path bent by
    the first steps' lower-order expansion of the gait)."""
    swimmer = replace(
        ROUGH, parapodia=(1, 4, 6), stroke_phase=math.radians(60), parapodium_lambda_n=3.0, coupling=coupling
    )
    result = swimmer.run(4.0, fmu_dir=fmu_dir, step=swimmer.settings().step / divisor).result
    expected = reference(swimmer, 4.0)
    got = np.array([result["body.com.x"][-1], result["body.com.y"][-1]])
    assert np.hypot(*expected) > 0.1  # it swims
    assert np.hypot(*(got - expected)) < 0.002 * np.hypot(*expected), (got, expected)


def test_gait_sends_the_mirrored_stroke_locked_to_the_wave(rough_runs):
    result = rough_runs["result"]
    phase, lag = result["gait.phase"], 2 * np.pi / 7
    for link in (1, 4, 7):
        left, right = (result[f"gait.parapodium[{2 * link - s}].angle"] for s in (1, 0))
        np.testing.assert_allclose(
            left, ROUGH.stroke_amplitude * np.sin(phase + link * lag + math.radians(45)), atol=1e-12
        )
        np.testing.assert_allclose(right, -left, atol=1e-15)
        np.testing.assert_allclose(result[f"body.parapodium[{2 * link}].angle"], right, atol=1e-12)


def test_without_a_fluid_the_centre_of_mass_stays_and_the_momentum_is_zero(fmu_dir):
    swimmer = replace(
        ROUGH, lambda_t=0.0, lambda_n=0.0, parapodium_lambda_t=0.0, parapodium_lambda_n=0.0, stroke_phase=1.0
    )
    _, result = run(swimmer, fmu_dir, 2.0)
    np.testing.assert_allclose(result["body.com.x"], 0.0, atol=1e-12)
    np.testing.assert_allclose(result["body.com.y"], 0.0, atol=1e-12)
    np.testing.assert_allclose(result["body.angular_momentum"], 0.0, atol=1e-12)
    assert np.ptp(result["body.parapodium[3].x"]) > 0.01 and np.ptp(result["body.link[1].theta"]) > 0.1


def test_the_stroke_phase_changes_the_rough_body_s_speed(rough_runs):
    """Pedundulatory locomotion: on the rough body (swimming with the wave, U < 0) the
    stroke at 45 degrees speeds it up against appendages held still; at 135 degrees much less."""
    held, best, worse = (rough_runs[name].U for name in ("held", "45", "135"))
    assert held < -0.02
    assert best < 1.04 * held, (best, held)  # at least 4 % faster
    assert abs(best - worse) > 0.025 * abs(held), (best, worse)


def test_a_stroke_half_a_period_later_is_the_mirror_image(rough_runs):
    """phi_p + 180 deg is phi_p's gait reflected (the wave half a period on is -phi, and the
    pair's strokes swap sides): the same U, the opposite turn."""
    a, b = rough_runs["45"], rough_runs["225"]
    assert abs(a.heading_rate) > 0.01
    assert b.U == pytest.approx(a.U, rel=0.005)
    assert b.heading_rate == pytest.approx(-a.heading_rate, rel=0.01)


def test_embedded_ground_friction_on_the_appendages_matches_an_independent_integration(fmu_dir):
    """simuun crawl --parapodia: the body's embedded friction acts on every element, the
    appendages under their own weight and along their own axes; the centre of mass after
    2.5 s agrees with the monolithic integration to 0.3 % of the distance crawled (0.05 %
    measured). Four links and a smoother law (v_eps 1 cm/s) keep the stiff reference short."""
    law = GroundFriction(regularisation_velocity=0.01, stribeck_velocity=0.03)
    crawler = Crawler(n_links=4, parapodia=(2,), stroke_phase=math.radians(30), parapodium_mass=0.02, friction=law)
    result = crawler.run(2.5, fmu_dir=fmu_dir).result
    expected = reference(crawler, 2.5)
    got = np.array([result["body.com.x"][-1], result["body.com.y"][-1]])
    assert np.hypot(*expected) > 0.015  # it crawls
    assert np.hypot(*(got - expected)) < 0.003 * np.hypot(*expected), (got, expected)


@pytest.mark.parametrize(
    "args, fragment",
    [
        (
            ["swim", "--parapodia", "--control", "cpg"],
            "--parapodia move by prescribed joint motion only (the explicit gait), not by the CPG's joint torques",
        ),
        (["swim", "--stroke-phase", "90"], "--stroke-phase needs --parapodia"),
        (["swim", "--parapodia", "8"], "parapodia go on links 1..7"),
        (["swim", "--parapodia", "--parapodium-length", "0"], "--parapodium-length must be positive, got 0 m"),
        (["build", "--parapodia", "--actuation", "torque"], "--parapodia needs --actuation prescribed"),
        (["crawl", "--stroke-amplitude", "20"], "--stroke-amplitude needs --parapodia"),
    ],
)
def test_bad_parapodia_options_are_refused_in_one_line(args, fragment, capsys, tmp_path):
    assert main([*args, "--out", str(tmp_path / "x")]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and fragment in err, err


@pytest.mark.parametrize(
    "model, fragment",
    [
        (lambda: Swimmer(parapodia=(8,)), r"parapodia go on links 1..7, got \(8,\)"),
        (lambda: Swimmer(parapodia=(3, 2)), "list each link carrying parapodia once, in increasing order"),
        (lambda: Swimmer(parapodia=(1,), parapodium_length=0.0), "parapodium_length must be positive, got 0 m"),
        (lambda: CpgSwimmer(parapodia=(1,)), "parapodia move by prescribed joint motion only"),
    ],
)
def test_bad_parapodia_are_refused_by_the_model(model, fragment):
    with pytest.raises(SimuunError, match=fragment):
        model()


def test_the_carrying_links_survive_an_ssp_file_and_bad_ones_are_refused(fmu_dir, tmp_path):
    system = replace(ROUGH, parapodia=(2, 5)).system(fmu_dir)
    assert Roles.of(system).appendages() == [(2, "left"), (2, "right"), (5, "left"), (5, "right")]
    read, _ = read_system(write_ssp(system, tmp_path / "p.ssp"), tmp_path / "unpacked")
    assert Roles.of(read) == Roles.of(system)
    read.annotations[ROLES]["parapodia"] = "2 x"
    with pytest.raises(SimuunError, match="parapodia must be a whole number"):
        Roles.of(read)


def test_the_figures_draw_each_appendage_from_its_link_to_its_tip(rough_runs, tmp_path):
    result = rough_runs["result"]
    roles = Roles(body="body", links=7, gait="gait", parapodia=ROUGH.parapodia)
    segments = appendage_segments(result, roles)
    assert segments.shape == (len(result), 14, 2, 2)
    np.testing.assert_allclose(segments[:, 9, 0, 0], result["body.link[5].x"])  # parapodium[10]: link 5, right
    lengths = np.hypot(*(segments[:, :, 1] - segments[:, :, 0]).transpose(2, 0, 1))
    np.testing.assert_allclose(lengths, ROUGH.parapodium_length, rtol=1e-9)  # thin links: hinge to tip
    tip_heading = np.arctan2(*(segments[:, 9, 1] - segments[:, 9, 0])[:, ::-1].T)
    np.testing.assert_allclose(np.cos(tip_heading - result["body.parapodium[10].theta"]), 1.0, atol=1e-9)
    assert plot_trajectories(result, roles, tmp_path / "p.png").stat().st_size > 10_000


def test_large_appendages_shorten_simuun_swim_s_step():
    """The default appendages leave the rough body's step; a large paddle's drag sets it,
    and the run at that step stays stable (docs/crawling.md: 0.0125 s diverges there)."""
    assert ROUGH.coupling is None and ROUGH.fluid_coupling == "separate"  # with parapodia, by default
    bare = replace(ROUGH, parapodia=(), coupling="separate")
    assert ROUGH.settings().step == bare.settings().step == pytest.approx(0.025)
    big = replace(ROUGH, parapodium_lambda_n=30.0, parapodium_length=0.05)
    assert big.settings().step == pytest.approx(0.025 * 10 * 0.1 / (2 * 30 * 0.05))

"""Distance sensing (report 2.4): ray and clearance geometry against hand-computed cases,
and the sensors FMU end to end."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from fmus.sensors.rays import (
    body_clearance,
    link_segments,
    pair_rays,
    point_segment_distances,
    ray_distances,
    segment_distances,
)
from simuun.build import FmuSpec, build_fmu

R2 = math.sqrt(0.5)


def ray(origin, direction, segments, max_range=10.0) -> float:
    return float(ray_distances([origin], [direction], segments, max_range)[0])


def unit(deg: float) -> tuple[float, float]:
    return math.cos(math.radians(deg)), math.sin(math.radians(deg))


# -- rays: hits --------------------------------------------------------------------------


def test_ray_hits_a_wall_ahead():
    assert ray((0, 0), (1, 0), [[2, -1, 2, 1]]) == pytest.approx(2.0, abs=1e-15)
    assert ray((0, 0), (1, 0), [[2, 1, 2, -1]]) == pytest.approx(2.0, abs=1e-15)  # either orientation
    # at 30 degrees to a horizontal wall y = 1: 1 / sin 30 = 2
    assert ray((0, 0), unit(30), [[-5, 1, 5, 1]]) == pytest.approx(2.0, abs=1e-14)
    # from (1, 2) at -135 degrees to the wall x = -1: 2 / cos 45
    assert ray((1, 2), unit(-135), [[-1, -10, -1, 10]]) == pytest.approx(2 * math.sqrt(2), abs=1e-14)
    # a slanted wall: x + y = 2, reached from the origin along the diagonal at sqrt(2)
    assert ray((0, 0), (R2, R2), [[2, 0, 0, 2]]) == pytest.approx(math.sqrt(2), abs=1e-14)


def test_nearest_of_several_walls_wins():
    walls = [[5, -1, 5, 1], [3, -1, 3, 1], [-1, -1, -1, 1], [4, -1, 4, 1], [2.5, 0.5, 2.5, 2]]
    assert ray((0, 0), (1, 0), walls) == pytest.approx(3.0, abs=1e-15)
    assert ray((0, 0), (-1, 0), walls) == pytest.approx(1.0, abs=1e-15)
    # the order of the segments does not matter
    for order in itertools.permutations(range(4)):
        assert ray((0, 0), (1, 0), [walls[k] for k in order]) == pytest.approx(3.0, abs=1e-15)


def test_ray_misses():
    wall = [[2, -1, 2, 1]]
    assert ray((0, 0), (-1, 0), wall, 7.0) == 7.0  # pointing away
    assert ray((3, 0), (1, 0), wall, 7.0) == 7.0  # the wall is behind
    assert ray((0, 0), (0, 1), wall, 7.0) == 7.0  # parallel to it
    assert ray((0, 0), (1, 0), [[2, 1e-3, 2, 1]], 7.0) == 7.0  # just beside either end
    assert ray((0, 0), (1, 0), [[2, -1, 2, -1e-3]], 7.0) == 7.0
    assert ray((0, 0), unit(45), [[2, -1, 2, 1]], 7.0) == 7.0  # the line is met at y = 2, off the segment
    assert ray((0, 0), (1, 0), wall, 1.5) == 1.5  # beyond the range: the range
    assert ray((0, 0), (1, 0), wall, 2.0) == pytest.approx(2.0, abs=1e-15)  # just at the range
    assert ray((0, 0), (1, 0), np.zeros((0, 4)), 3.0) == 3.0  # no walls at all


def test_each_ray_has_its_own_range():
    d = ray_distances([[0, 0], [0, 0], [0, 0]], [[1, 0], [1, 0], [-1, 0]], [[2, -1, 2, 1]], [1.0, 5.0, 4.0])
    np.testing.assert_allclose(d, [1.0, 2.0, 4.0], rtol=0, atol=1e-15)
    assert ray_distances(np.zeros((0, 2)), np.zeros((0, 2)), [[2, -1, 2, 1]], 1.0).shape == (0,)


def test_parallel_and_collinear_walls():
    assert ray((0, 0), (1, 0), [[0, 1, 3, 1]], 9.0) == 9.0  # parallel, off its line: never met
    assert ray((0, 0), (1, 0), [[-3, -1e-6, 3, -1e-6]], 9.0) == 9.0
    assert ray((0, 0), (1, 0), [[2, 0, 3, 0]]) == pytest.approx(2.0, abs=1e-15)  # collinear ahead: nearer end
    assert ray((0, 0), (1, 0), [[3, 0, 2, 0]]) == pytest.approx(2.0, abs=1e-15)
    assert ray((0, 0), (-1, 0), [[-3, 0, -2, 0]]) == pytest.approx(2.0, abs=1e-15)
    assert ray((0, 0), (1, 0), [[-3, 0, -2, 0]], 9.0) == 9.0  # collinear behind
    assert ray((2.5, 0), (1, 0), [[2, 0, 3, 0]]) == 0.0  # starting on it
    assert ray((2.5, 0), (-1, 0), [[2, 0, 3, 0]]) == 0.0
    assert ray((3, 0), (1, 0), [[2, 0, 3, 0]]) == 0.0  # on its end, pointing out
    # collinear along a slanted line
    assert ray((0, 0), (R2, R2), [[2, 2, 3, 3]]) == pytest.approx(2 * math.sqrt(2), abs=1e-14)
    # starting on a wall that crosses the ray's line
    assert ray((0, 0), (1, 0), [[-1, -1, 1, 1]]) == 0.0
    assert ray((0, 0), (0, 1), [[-1, 0, 1, 0], [-1, 2, 1, 2]]) == 0.0


def test_end_points_and_polyline_joints_are_no_gap():
    # exactly at a segment's end point, at either end
    assert ray((0, 0), (1, 0), [[2, 0, 2, 1]]) == pytest.approx(2.0, abs=1e-15)
    assert ray((0, 0), (1, 0), [[2, -1, 2, 0]]) == pytest.approx(2.0, abs=1e-15)
    assert ray((0, 0), (0.6, 0.8), [[3, 4, 5, 4]]) == pytest.approx(5.0, abs=1e-14)
    # the joint of two consecutive segments of a polyline, straight and bent
    assert ray((0, 0), (1, 0), [[2, -1, 2, 0], [2, 0, 2, 1]]) == pytest.approx(2.0, abs=1e-15)
    assert ray((0, 0), (0.6, 0.8), [[1, 6, 3, 4], [3, 4, 5, 6]]) == pytest.approx(5.0, abs=1e-14)


def test_rays_from_inside_a_square_see_its_walls_everywhere():
    """A closed polyline around the origin: every ray hits it, corners included, at
    1 / max(|cos|, |sin|) from the centre of the square |x|, |y| <= 1."""
    square = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    seg = np.hstack((square[:-1], square[1:]))
    phi = np.concatenate((np.linspace(0, 2 * np.pi, 3601), np.radians([45, 135, 225, 315])))
    d = ray_distances(np.zeros((len(phi), 2)), np.column_stack((np.cos(phi), np.sin(phi))), seg, 100.0)
    expected = 1.0 / np.maximum(np.abs(np.cos(phi)), np.abs(np.sin(phi)))
    np.testing.assert_allclose(d, expected, rtol=1e-12)
    np.testing.assert_allclose(d[-4:], math.sqrt(2), rtol=1e-12)


def test_rays_aimed_at_the_corners_of_a_hexagon():
    """Regular hexagon of circumradius 1: aimed at a corner the ray reads 1; at angle delta
    from an edge's normal it reads cos 30 / cos delta."""
    corners = np.radians(60 * np.arange(7) + 10)
    pts = np.column_stack((np.cos(corners), np.sin(corners)))
    seg = np.hstack((pts[:-1], pts[1:]))
    at_corners = ray_distances(np.zeros((6, 2)), pts[:6], seg, 5.0)
    np.testing.assert_allclose(at_corners, 1.0, rtol=1e-12)
    delta = np.radians(np.linspace(-29.9, 29.9, 61))
    phi = np.radians(40) + delta  # the normal of the edge from 10 to 70 degrees
    d = ray_distances(np.zeros((len(phi), 2)), np.column_stack((np.cos(phi), np.sin(phi))), seg, 5.0)
    np.testing.assert_allclose(d, math.cos(math.radians(30)) / np.cos(delta), rtol=1e-12)


def _scene(rng, n_rays=60, n_walls=25):
    origins = rng.uniform(-2, 2, (n_rays, 2))
    phi = rng.uniform(0, 2 * np.pi, n_rays)
    directions = np.column_stack((np.cos(phi), np.sin(phi)))
    centres = rng.uniform(-3, 3, (n_walls, 2))
    tilt = rng.uniform(0, np.pi, n_walls)
    half = rng.uniform(0.2, 1.5, (n_walls, 1)) * np.column_stack((np.cos(tilt), np.sin(tilt)))
    segments = np.hstack((centres - half, centres + half))
    ranges = rng.uniform(0.5, 4, n_rays)
    return origins, directions, segments, ranges


def test_vectorised_equals_a_loop_of_single_calls():
    origins, directions, segments, ranges = _scene(np.random.default_rng(7))
    d = ray_distances(origins, directions, segments, ranges)
    single = np.array(
        [min([ray(o, r, [s], np.inf) for s in segments] + [rng]) for o, r, rng in zip(origins, directions, ranges)]
    )
    np.testing.assert_allclose(d, single, rtol=1e-12, atol=0)
    # the scene is varied: some rays see a wall within range, some do not
    assert 10 < np.sum(d < ranges) < len(d) - 10


def test_readings_do_not_change_when_the_scene_is_rotated_and_moved():
    origins, directions, segments, ranges = _scene(np.random.default_rng(11))
    d = ray_distances(origins, directions, segments, ranges)
    for angle, shift in ((0.7, (3.0, -12.5)), (math.pi, (0.0, 0.0)), (-2.2, (100.0, 40.0))):
        c, s = math.cos(angle), math.sin(angle)
        rot = np.array([[c, -s], [s, c]])
        move = lambda p: p @ rot.T + np.asarray(shift)  # noqa: E731, B023 - used within the pass
        seg = np.hstack((move(segments[:, :2]), move(segments[:, 2:])))
        moved = ray_distances(move(origins), directions @ rot.T, seg, ranges)
        np.testing.assert_allclose(moved, d, rtol=1e-9, atol=1e-9)


# -- sensor pairs -----------------------------------------------------------------------------


def test_pair_rays_left_is_counter_clockwise():
    # a link heading 90 degrees (along +y) with a 90 degree pair: left looks to -x, right to +x
    origins, left, right = pair_rays([0.3], [0.4], [math.pi / 2], [0], [math.pi / 2])
    np.testing.assert_allclose(origins, [[0.3, 0.4]], atol=0)
    np.testing.assert_allclose(left, [[-1, 0]], atol=1e-15)
    np.testing.assert_allclose(right, [[1, 0]], atol=1e-15)


def test_pair_rays_on_several_links():
    x, y, theta = [0.0, 1.0, 2.0], [0.0, 10.0, 20.0], [0.0, math.pi / 2, math.pi]
    origins, left, right = pair_rays(x, y, theta, [0, 2, 2], [math.pi / 4, math.pi / 2, 0.0])
    np.testing.assert_allclose(origins, [[0, 0], [2, 20], [2, 20]], atol=0)
    np.testing.assert_allclose(left, [[R2, R2], [0, -1], [-1, 0]], atol=1e-15)  # pi + pi/2 points to -y
    np.testing.assert_allclose(right, [[R2, -R2], [0, 1], [-1, 0]], atol=1e-15)


def test_pair_readings_in_a_corridor():
    """A link at (0, 0.1) heading +x in the corridor |y| <= 0.3 sees the upper wall at
    0.2 / sin(alpha) to its left and the lower one at 0.4 / sin(alpha) to its right."""
    walls = [[-5, 0.3, 5, 0.3], [-5, -0.3, 5, -0.3]]
    alpha = np.radians([30, 45, 90])
    origins, left, right = pair_rays([0.0], [0.1], [0.0], [0, 0, 0], alpha)
    d = ray_distances(np.vstack((origins, origins)), np.vstack((left, right)), walls, 10.0)
    np.testing.assert_allclose(d, [0.4, 0.2 * math.sqrt(2), 0.2, 0.8, 0.4 * math.sqrt(2), 0.4], rtol=1e-12)


# -- clearance ---------------------------------------------------------------------------


def test_point_segment_distances_by_hand():
    seg = [[0, 0, 2, 0], [0, 0, 0, 1]]
    pts = [[1, 1], [3, 1], [-1, -1], [0.5, 0], [1, -0.25], [0, 3]]
    expected = [
        [1, 1],  # the foot inside the first, the end of the second
        [math.sqrt(2), 3],  # beyond the end
        [math.sqrt(2), math.sqrt(2)],  # before the start
        [0, 0.5],  # on it
        [0.25, math.hypot(1, 0.25)],
        [3, 2],
    ]
    np.testing.assert_allclose(point_segment_distances(pts, seg), expected, rtol=1e-15, atol=1e-15)
    # a degenerate segment is its point
    np.testing.assert_allclose(point_segment_distances([[3, 4]], [[0, 0, 0, 0]]), [[5]], rtol=1e-15)


def test_segment_distances_by_hand():
    a = [[0, 0, 1, 0]]
    b = [
        [0.5, -1, 0.5, 1],  # crossing
        [0, 1, 1, 1],  # parallel, 1 away
        [0.5, 0, 0.5, 1],  # touching at a point (T)
        [2, 0, 3, 0],  # collinear, 1 apart
        [2, -1, 2, 1],  # beyond the end
        [0.25, 0.5, 2, 2],
    ]  # slanted, nearest at its start
    np.testing.assert_allclose(segment_distances(a, b), [[0, 1, 0, 1, 1, 0.5]], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(segment_distances(b, a), np.array([[0, 1, 0, 1, 1, 0.5]]).T, atol=1e-15)


def test_link_segments_by_hand():
    np.testing.assert_allclose(
        link_segments([1.0, 0.0], [2.0, 0.0], [0.0, math.pi / 2], [0.2, 0.4]),
        [[0.9, 2, 1.1, 2], [0, -0.2, 0, 0.2]],
        atol=1e-15,
    )


def test_body_clearance_by_hand():
    wall = [[-1, 0.5, 1, 0.5]]
    # a link of length 0.2 and width 0.04 parallel to a wall 0.5 away
    d, k = body_clearance([0.0], [0.0], [0.0], [0.2], [0.04], wall)
    assert d == pytest.approx(0.48, abs=1e-15) and k == 0
    # turned towards it: its end is 0.1 nearer
    assert body_clearance([0.0], [0.0], [math.pi / 2], [0.2], [0.04], wall)[0] == pytest.approx(0.38, abs=1e-15)
    # a wall across the link's axis, beyond its end
    assert body_clearance([0.0], [0.0], [0.0], [0.2], [0.04], [[1, -1, 1, 1]])[0] == pytest.approx(0.88, abs=1e-15)
    # just touching, and crossing
    assert body_clearance([0.0], [0.48], [0.0], [0.2], [0.04], wall)[0] == pytest.approx(0.0, abs=1e-15)
    d, _ = body_clearance([0.0], [0.45], [math.pi / 2], [0.2], [0.04], wall)
    assert d <= 0 and d == pytest.approx(-0.02, abs=1e-15)
    # the nearest link, 0-based
    d, k = body_clearance([0, 0.1, 0.2], [0, 0.3, 0.1], [0, 0, 0], [0.1] * 3, [0.02, 0.02, 0.0], wall)
    assert k == 1 and d == pytest.approx(0.19, abs=1e-15)
    assert body_clearance([0.0], [0.0], [0.0], [0.1], [0.0], np.zeros((0, 4))) == (math.inf, 0)


# -- the FMU ---------------------------------------------------------------------------------

CORRIDOR = json.dumps({"walls": [[[-5, 0.3], [5, 0.3]], [[-5, -0.3], [5, -0.3]]]})


@pytest.fixture(scope="session")
def sensors_fmu(fmu_dir):
    return build_fmu(FmuSpec("sensors", 7, sensors=(1, 1)), fmu_dir)


class Sensors:
    """One instance of the sensors FMU, initialised with ``parameters``."""

    count = 0

    def __init__(self, path, unzip_root, walls: str, **parameters):
        from orchestrator.instance import LogBook, _callbacks

        Sensors.count += 1
        self.name = f"sensors{Sensors.count}"
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(path), str(unzip_root / self.name)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self.log = LogBook()
        self.callbacks = _callbacks(self.log)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setString([self.vr["walls"]], [walls])
        if "seed" in parameters:
            self.fmu.setInteger([self.vr["seed"]], [parameters.pop("seed")])
        self.set(parameters)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, values: dict) -> None:
        if values:
            self.fmu.setReal([self.vr[k] for k in values], list(values.values()))

    def pose(self, x, y, theta) -> None:
        self.set(
            {
                f"link[{i}].{q}": float(v)
                for q, vs in (("x", x), ("y", y), ("theta", theta))
                for i, v in enumerate(vs, start=1)
            }
        )

    def get(self, *names) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, h: float = 0.01) -> None:
        self.fmu.doStep(self.t, h)
        self.t += h

    def messages(self, level: str) -> list[str]:
        return [m for label, m in self.log.messages.get(self.name, []) if label == level]

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


READINGS = ("sensor[1].left", "sensor[1].right", "sensor[2].left", "sensor[2].right")
WHISKERS = ("whisker[1].left", "whisker[1].right", "whisker[2].left", "whisker[2].right")
CLEAR = ("clearance", "contact", "min_clearance", "touched")
# a straight body along +x at y = 0.1, head (link 1) at x = 0.3, links 0.1 long
BODY_X = 0.3 - 0.1 * np.arange(7)


def test_sensors_fmu_reads_a_corridor(sensors_fmu, tmp_path):
    widths = {f"link[{i}].width": 0.04 for i in range(1, 8)}
    s = Sensors(
        sensors_fmu,
        tmp_path,
        CORRIDOR,
        **{
            "sensor[1].angle": math.pi / 4,
            "sensor[2].angle": math.pi / 2,
            "sensor[2].range": 0.3,
            "whisker_length": 0.25,
        },
        **widths,
    )
    y = np.full(7, 0.1)
    y[4] = 0.2  # link 5 nearer the upper wall
    s.pose(BODY_X, y, np.zeros(7))
    # 45 degrees: 0.2 / sin 45 up, 0.4 / sin 45 down; 90 degrees: 0.2 up, 0.4 down, beyond
    # the 0.3 m range of pair 2: the range
    np.testing.assert_allclose(s.get(*READINGS), [0.2 * math.sqrt(2), 0.4 * math.sqrt(2), 0.2, 0.3], rtol=1e-12)
    assert s.get(*WHISKERS) == [0.0, 0.0, 1.0, 0.0]  # only the 0.2 m reading is within 0.25 m
    # the nearest link is link 5: 0.1 - 0.02 from the upper wall
    np.testing.assert_allclose(s.get(*CLEAR), [0.08, 0, 0.08, 0], rtol=1e-12, atol=1e-15)
    s.step()

    # the head turned by 90 degrees (facing +y) and moved to the middle: pair 1 at
    # 90 + 45 and 90 - 45 degrees sees both walls at 0.3 / sin 45, pair 2 looks along the
    # corridor (at 180 and 0 degrees) and sees nothing within its range
    s.pose(np.r_[0.5, BODY_X[1:]], np.r_[0.0, y[1:]], np.r_[math.pi / 2, np.zeros(6)])
    np.testing.assert_allclose(s.get(*READINGS), [0.3 * math.sqrt(2), 0.3 * math.sqrt(2), 0.3, 0.3], rtol=1e-12)
    # the head's end is 0.05 from its centre along y: 0.3 - 0.05 - 0.02 to the upper wall
    np.testing.assert_allclose(s.get("clearance"), [0.08], rtol=1e-12)  # link 5 is still nearest
    s.set({"link[5].y": 0.0})
    # now links 2-7 at y = 0.1 are nearest: 0.2 - 0.02 (the head is 0.23 away)
    np.testing.assert_allclose(s.get("clearance", "min_clearance"), [0.18, 0.08], rtol=1e-12)
    assert not s.messages("warning")
    s.step()

    # link 3 crosses the lower wall: contact, touched; a warning names the link once
    s.set({"link[3].y": -0.29})
    np.testing.assert_allclose(s.get(*CLEAR), [-0.01, 1, -0.01, 1], rtol=1e-12)
    s.step()
    warnings = s.messages("warning")
    assert len(warnings) == 1 and "touches a wall at t=0.02 s (link 3)" in warnings[0]
    # back off the wall: no contact now, but it did touch
    s.set({"link[3].y": 0.1})
    np.testing.assert_allclose(s.get(*CLEAR), [0.18, 0, -0.01, 1], rtol=1e-12)
    s.step()
    s.set({"link[3].y": -0.295})
    s.step()
    assert len(s.messages("warning")) == 1
    assert not s.messages("error")
    s.free()


def test_sensors_fmu_noise_is_seeded(sensors_fmu, tmp_path):
    noisy = {"noise": 0.01, "sensor[2].range": 0.3}
    a = Sensors(sensors_fmu, tmp_path, CORRIDOR, seed=3, **noisy)
    b = Sensors(sensors_fmu, tmp_path, CORRIDOR, seed=3, **noisy)
    c = Sensors(sensors_fmu, tmp_path, CORRIDOR, seed=4, **noisy)
    exact = Sensors(sensors_fmu, tmp_path, CORRIDOR, seed=3, **{"noise": 0.0, "sensor[2].range": 0.3})
    # the default angles are 45 and 90 degrees for two pairs
    truth = [0.2 * math.sqrt(2), 0.4 * math.sqrt(2), 0.2, 0.3]
    runs = {s: [] for s in (a, b, c, exact)}
    for _ in range(5):
        for s in runs:
            s.pose(BODY_X, np.full(7, 0.1), np.zeros(7))
            runs[s].append(s.get(*READINGS))
            s.step()
    ra, rb, rc, re = (np.array(runs[s]) for s in (a, b, c, exact))
    np.testing.assert_array_equal(ra, rb)  # same seed: the same readings
    np.testing.assert_allclose(re, np.tile(truth, (5, 1)), rtol=1e-12)  # no noise: exact
    seen = slice(0, 3)
    assert np.all(ra[:, seen] != rc[:, seen])  # another seed: other errors
    err = ra[:, seen] - re[:, seen]
    assert np.all(err != 0) and np.abs(err).max() < 0.05 and np.std(err) > 0.002
    assert len({tuple(row) for row in ra[:, seen]}) == 5  # new errors every step
    np.testing.assert_array_equal(ra[:, 3], 0.3)  # a reading that saw no wall stays the range
    for s in runs:
        s.free()


@pytest.mark.parametrize(
    "walls,fault",
    [
        ("[[[0, 0], [1]]]", r"walls 'inline JSON': walls\[0\]\[1\] must be a point \[x, y\], got a list of 1$"),
        ("no_such_layout.json", r"walls 'no_such_layout.json': no such file"),
        ("", r"walls: no wall layout given"),
    ],
)
def test_sensors_fmu_refuses_a_bad_walls_parameter(sensors_fmu, tmp_path, walls, fault):
    import re

    s = Sensors(sensors_fmu, tmp_path, walls)
    errors = s.messages("error")
    assert errors and re.search(fault, errors[-1]), errors
    assert errors[-1].startswith(f"{s.name}: ")
    with pytest.raises(Exception, match="fmi2DoStep"):
        s.step()
    s.fmu.freeInstance()


def test_sensors_fmu_reads_a_layout_file(sensors_fmu, tmp_path):
    path = tmp_path / "box.txt"
    path.write_text("# a wall 0.5 ahead of the head, across\n0.8 -1\n0.8 1\n")
    s = Sensors(sensors_fmu, tmp_path, str(path), **{"sensor[1].angle": 0.0, "sensor[1].range": 2.0})
    s.pose(BODY_X, np.zeros(7), np.zeros(7))
    # pair 1 at 0 degrees looks straight ahead from x = 0.3 at both sides
    np.testing.assert_allclose(s.get("sensor[1].left", "sensor[1].right"), [0.5, 0.5], rtol=1e-12)
    # the head's front end is at 0.35, width 0: clearance 0.45
    np.testing.assert_allclose(s.get("clearance"), [0.45], rtol=1e-12)
    s.free()


def test_sensors_fmu_reports_the_heads_offset_and_the_exit(sensors_fmu, tmp_path):
    layout = json.dumps(
        {
            "walls": [[[-5, 0.3], [5, 0.3]], [[-5, -0.3], [5, -0.3]]],
            "midline": [[-5, 0], [5, 0]],
            "exit": [[1, -0.3], [1, 0.3]],
        }
    )
    s = Sensors(sensors_fmu, tmp_path, layout)
    s.pose(BODY_X, np.full(7, 0.1), np.zeros(7))
    assert s.get("head_offset", "exited") == pytest.approx([0.1, 0.0])  # left of the midline: > 0
    s.step()
    s.pose(BODY_X + 0.65, np.full(7, -0.05), np.zeros(7))  # head at x = 0.95: not yet out
    assert s.get("head_offset", "exited") == pytest.approx([-0.05, 0.0])
    s.step()
    s.pose(BODY_X + 0.75, np.full(7, -0.05), np.zeros(7))  # head at x = 1.05
    s.step()  # the step that crossed x = 1
    assert s.get("exited") == [1.0]
    s.pose(BODY_X, np.zeros(7), np.zeros(7))  # swimming back: stays out
    s.step()
    assert s.get("exited") == [1.0]
    s.free()


def test_sensors_fmu_state_holds_the_noise_generator_and_the_history(sensors_fmu, tmp_path):
    s = Sensors(sensors_fmu, tmp_path, CORRIDOR, noise=0.01, seed=5)
    y = np.full(7, 0.25)

    def run(steps):
        out = []
        for k in range(steps):
            s.pose(BODY_X, y + 0.01 * k, np.zeros(7))  # drifts into the upper wall at k = 4
            s.step()
            out.append(s.get(*READINGS, "min_clearance", "touched"))
        return np.array(out)

    state = s.fmu.getFMUstate()
    first = run(8)
    s.fmu.setFMUstate(state)
    again = run(8)
    np.testing.assert_array_equal(first, again)
    assert first[-1, -1] == 1.0 and first[0, -1] == 0.0  # touched on the way, restored untouched
    s.free()


def test_sensors_fmu_carries_the_bundled_layouts(sensors_fmu, tmp_path):
    """``walls = "corridor"`` needs no file beside the FMU: the layouts are in its resources."""
    from zipfile import ZipFile

    with ZipFile(sensors_fmu) as fmu:
        assert any(n.endswith("sensors/layouts/maze.json") for n in fmu.namelist())
    s = Sensors(sensors_fmu, tmp_path, "corridor", **{"sensor[2].angle": math.pi / 2})
    s.pose(BODY_X, np.full(7, 0.1), np.zeros(7))  # the corridor's walls are at y = +/-0.3
    np.testing.assert_allclose(s.get("sensor[2].left", "sensor[2].right"), [0.2, 0.4], rtol=1e-12)
    assert s.get("head_offset") == pytest.approx([0.1])
    s.free()

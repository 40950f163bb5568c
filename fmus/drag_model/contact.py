"""Solid walls: a stiff, damped penalty contact with wall friction on the body's elements
(report section 2.4 gives walls only as something the sensors see; this makes them felt).

An element is a link, or a parapodium, taken as a capsule: its axis segment, ``length``
long through its centre ``(x, y)`` along its heading ``theta``, thickened by half its
``width``. Where it overlaps a wall segment by a depth ``delta`` (m), the wall pushes it
back along the contact normal ``n`` at the element's deepest point ``p`` and resists its
sliding along the wall (a link lying along a wall touches it at both its axis ends, a
wall's free end poking into a link's side touches it there)::

    F_N = max(0, (k (delta + h delta_dot) + c delta_dot) / (1 + (h c + h^2 k) / m_c))
    F_T = -min(mu F_N, m_c |v_T| / (2 h)) v_T / |v_T|

with ``delta_dot = -v_p . n`` the rate of penetration and ``v_T`` the sliding velocity of
``p`` (the element's velocity plus ``omega x (p - centre)``), and the force's moment
about the centre as a torque.

Why this form. The force is computed from the poses at the start of a communication
step ``h`` and held over it while the body moves: an explicit coupling of a spring
``k`` and a damper ``c`` to a mass ``m``. Held that way a penalty spring gains energy
at any step unless ``h c / m > h^2 k / (2 m)``, and is unstable once ``h c / m`` nears 2
(see :func:`coupling_spectral_radius`): with the spread of effective masses along a
chain (a quarter of a link's mass at a free link end, the whole body for a push at its
middle) no fixed ``k, c`` is both stiff and stable at the closed loop's 0.01 s step.
The denominator makes the force the one that would hold at the end of the step if the
element moved as a free mass ``m_c``: a linearly implicit penalty. For any effective mass
``m >= m_c`` the coupled map is then stable whatever ``k`` and ``c`` (the stiffer, the
closer the force comes to removing a penetration of a mass ``m_c`` in one step, an
effective stiffness of at most ``m_c / h^2``); ``m_c`` is therefore a lower bound of the
effective mass: for each contact and direction, a fraction of the mass the element alone
offers the force there (:meth:`WallContact.effective_masses`: a quarter of a rod's mass
across an end, all of it along the rod), shared among the element's contacts; joined to a
chain, the element only drags more mass along. The friction is bounded
the same way: it never exceeds the Coulomb bound ``mu F_N``, nor the force that would
stop half the sliding of a mass ``m_c`` within the step (stopping all of it, a damper of
``h c / m = 1``, is at the edge of stability under linear extrapolation, and beyond it
for any lighter effective mass).

The far side. The normal points from the wall's nearest point to the element's axis, so
an axis that crossed a wall would be pushed on through. Each element therefore keeps,
for every wall segment, the side of the segment's line its centre was on when it last
did not overlap the segment (:meth:`WallContact.remember`); while it overlaps, the
normal is that side's, and an axis that crossed the line is pushed back from its
deepest end. A polyline's joints are counted once: a nearest point at the end of a
segment that the next one continues belongs to the next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

_EPS = 1e-12


def segment_gaps(a: NDArray, b: NDArray) -> NDArray:
    """Least distance between segments ``a`` (K, 4) and ``b`` (K, 4), row by row: (K,)
    (the closest points of two segments, Ericson, Real-Time Collision Detection, 5.1.9)."""
    p1, d1 = a[:, 0:2], a[:, 2:4] - a[:, 0:2]
    p2, d2 = b[:, 0:2], b[:, 2:4] - b[:, 0:2]
    r = p1 - p2
    aa = np.sum(d1 * d1, axis=-1)
    ee = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    bb = np.sum(d1 * d2, axis=-1)
    denom = aa * ee - bb * bb
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > _EPS * aa * ee, np.clip((bb * f - c * ee) / denom, 0.0, 1.0), 0.0)
        u = (bb * s + f) / ee
        s = np.where(u < 0, np.clip(-c / aa, 0.0, 1.0), np.where(u > 1, np.clip((bb - c) / aa, 0.0, 1.0), s))
    u = np.clip(u, 0.0, 1.0)
    gap = p1 + s[:, None] * d1 - (p2 + u[:, None] * d2)
    return np.hypot(gap[:, 0], gap[:, 1])


def continued_ends(walls: list[NDArray]) -> NDArray:
    """For each segment of ``walls`` (polylines), in the order of
    :attr:`~fmus.sensors.walls.Layout.segments`: whether the next segment starts at its end."""
    flags = []
    for polyline in walls:
        k = len(polyline) - 1
        flags += [True] * (k - 1) + [False]
    return np.array(flags, dtype=bool)


@dataclass
class Contacts:
    """The contact forces of one configuration."""

    force: NDArray  # (N, 2) world frame, on each element's centre (N)
    torque: NDArray  # (N,) about each element's centre (N m)
    count: NDArray  # (N,) wall segments each element overlaps
    depth: NDArray  # (N,) each element's deepest overlap (m), 0 when free


def coupling_spectral_radius(
    stiffness_ratio: float,
    damping_ratio: float,
    mass_ratio: float = 1.0,
    implicit: bool = True,
    extrapolation: str = "linear",
) -> float:
    """Spectral radius of one communication step of a mass ``m`` under a penalty contact
    force computed at the step's start (as this module does, with contact mass ``m_c``)
    and held (``extrapolation="constant"``) or extrapolated linearly from the last two
    steps (``"linear"``, as the closed loop's master predicts the body's forces) over the
    step, the body integrating it exactly. < 1: the coupling is stable.

    ``stiffness_ratio`` is ``h^2 k / m``, ``damping_ratio`` ``h c / m``, ``mass_ratio``
    ``m / m_c``; ``implicit=False``: the plain penalty ``-k x - c v``.
    """
    a, b = float(stiffness_ratio), float(damping_ratio)
    denominator = 1.0 + (a + b) * mass_ratio if implicit else 1.0
    # state (x, h v, h^2 F_prev / m): the force's scaled value from the state at the step's start
    force = np.array([-a, -(a if implicit else 0.0) - b, 0.0]) / denominator
    previous = np.array([0.0, 0.0, 1.0])
    ramp = force - previous if extrapolation == "linear" else np.zeros(3)
    if extrapolation not in ("linear", "constant"):
        raise ValueError(f"extrapolation is linear or constant, got {extrapolation!r}")
    position = np.array([1.0, 1.0, 0.0]) + force / 2 + ramp / 6
    velocity = np.array([0.0, 1.0, 0.0]) + force + ramp / 2
    return float(np.max(np.abs(np.linalg.eigvals(np.vstack((position, velocity, force))))))


class WallContact:
    """Penalty contact of N elements with the wall segments of a layout (see the module).

    ``segments`` (M, 4) rows ``x1, y1, x2, y2``; ``continued`` (M,): whether the next
    segment continues each one (:func:`continued_ends`); ``stiffness`` k (N/m),
    ``damping`` c (N s/m), ``friction`` mu; ``masses`` (kg, per element) and ``mass_fraction``:
    each contact's m_c is that fraction of the element's own effective mass at the contact
    point in the direction of the force (:meth:`effective_masses`), shared among the
    element's contacts.
    """

    def __init__(
        self,
        segments: ArrayLike,
        continued: ArrayLike,
        lengths: ArrayLike,
        widths: ArrayLike,
        stiffness: float,
        damping: float,
        friction: float,
        masses: ArrayLike,
        mass_fraction: float,
    ):
        self.segments = np.asarray(segments, dtype=float).reshape(-1, 4)
        self.continued = np.asarray(continued, dtype=bool).reshape(-1)
        self.lengths = np.asarray(lengths, dtype=float)
        self.radii = 0.5 * np.asarray(widths, dtype=float)
        self.stiffness, self.damping, self.friction = float(stiffness), float(damping), float(friction)
        self.masses = np.broadcast_to(np.asarray(masses, dtype=float), self.lengths.shape).copy()
        self.inertias = self.masses * self.lengths**2 / 12  # of a thin rod: less than the capsule's
        self.mass_fraction = float(mass_fraction)
        d = self.segments[:, 2:4] - self.segments[:, 0:2]
        self.lengths_of_segments = np.hypot(d[:, 0], d[:, 1])
        self.tangents = d / self.lengths_of_segments[:, None]
        self.normals = np.column_stack((-self.tangents[:, 1], self.tangents[:, 0]))  # to each segment's left
        self.sides: NDArray | None = None  # (N, M): +1 left of a segment's line, -1 right
        # the last pose (its bytes) and its geometry
        self._last: tuple[bytes, tuple[NDArray, NDArray, NDArray, NDArray, NDArray]] | None = None

    def _geometry(self, x: NDArray, y: NDArray, theta: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        """Each element's axis ends (N, 4); for every element and segment the least distance
        between the axis and the segment (N, M; inf where the centre is out of reach of
        the segment, farther than half the element's length and its radius), the centre's
        signed distance from the segment's line (> 0 on its left) and whether the centre
        lies abreast of the segment. Kept for the last pose: the FMU asks for the forces
        and then steps from the same pose."""
        key = np.concatenate((x, y, theta)).tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        half = 0.5 * self.lengths
        axis = np.column_stack((np.cos(theta), np.sin(theta)))
        centres = np.column_stack((x, y))
        ends = np.hstack((centres - half[:, None] * axis, centres + half[:, None] * axis))  # tail end, head end
        ox = x[:, None] - self.segments[None, :, 0]
        oy = y[:, None] - self.segments[None, :, 1]
        along = ox * self.tangents[None, :, 0] + oy * self.tangents[None, :, 1]
        line = ox * self.normals[None, :, 0] + oy * self.normals[None, :, 1]
        beyond = along - np.clip(along, 0.0, self.lengths_of_segments[None, :])
        near = np.hypot(beyond, line) <= (half + self.radii)[:, None]
        distance = np.full(line.shape, np.inf)
        i, j = np.nonzero(near)
        if len(i):
            distance[i, j] = segment_gaps(ends[i], self.segments[j])
        abreast = beyond == 0.0
        geometry = centres, ends, distance, line, abreast
        self._last = (key, geometry)
        return geometry

    def remember(self, x: ArrayLike, y: ArrayLike, theta: ArrayLike) -> None:
        """Note, for each element and segment it does not overlap, the side of the
        segment's line its centre is on (called once per step, at the step's start)."""
        x, y, theta = (np.asarray(v, dtype=float) for v in (x, y, theta))
        _, _, distance, line, _ = self._geometry(x, y, theta)
        side = np.where(line >= 0, 1.0, -1.0)
        if self.sides is None:
            self.sides = side
            return
        free = distance >= self.radii[:, None]
        self.sides = np.where(free, side, self.sides)

    def forces(
        self, x: ArrayLike, y: ArrayLike, theta: ArrayLike, vx: ArrayLike, vy: ArrayLike, omega: ArrayLike, h: float
    ) -> Contacts:
        """The contact forces for these poses and velocities, held over a step ``h``."""
        x, y, theta, vx, vy, omega = (np.asarray(v, dtype=float) for v in (x, y, theta, vx, vy, omega))
        n = len(x)
        if self.sides is None:
            self.remember(x, y, theta)
        centres, ends, distance, line, abreast = self._geometry(x, y, theta)
        zero = Contacts(np.zeros((n, 2)), np.zeros(n), np.zeros(n), np.zeros(n))
        i, j = np.nonzero(distance < self.radii[:, None])
        if len(i) == 0:
            return zero
        element, point, normal, depth = self._contact_points(i, j, ends, distance, line, abreast)
        if len(element) == 0:
            return zero
        # each contact of an element gets its share of the contact mass, so that an element
        # touching at two points is not pushed twice as hard as one mass m_c allows
        count = np.bincount(element, minlength=n).astype(float)
        arm = point - centres[element]
        share = self.mass_fraction / count[element]
        m = share * self.effective_masses(element, arm, normal)
        velocity = np.column_stack((vx[element] - omega[element] * arm[:, 1], vy[element] + omega[element] * arm[:, 0]))
        normal_speed = np.einsum("pk,pk->p", velocity, normal)
        rate = -normal_speed  # of the penetration
        k, c = self.stiffness, self.damping
        push = np.maximum(0.0, (k * (depth + h * rate) + c * rate) / (1.0 + (h * c + h * h * k) / m))
        sliding = velocity - normal_speed[:, None] * normal
        slip = np.hypot(sliding[:, 0], sliding[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            along = np.where(slip[:, None] > _EPS, sliding / slip[:, None], 0.0)
        m_t = share * self.effective_masses(element, arm, along)
        grip = np.minimum(self.friction * push, 0.5 * m_t * slip / h)  # half the sliding stopped per step
        friction = -grip[:, None] * along
        pair_force = push[:, None] * normal + friction
        force = np.zeros((n, 2))
        np.add.at(force, element, pair_force)
        torque = np.zeros(n)
        np.add.at(torque, element, arm[:, 0] * pair_force[:, 1] - arm[:, 1] * pair_force[:, 0])
        deepest = np.zeros(n)
        np.maximum.at(deepest, element, depth)
        return Contacts(force, torque, count, deepest)

    def effective_masses(self, element: NDArray, arm: NDArray, direction: NDArray) -> NDArray:
        """The mass a force along ``direction`` (unit rows) at ``arm`` from an element's centre
        meets in that element alone, free: ``1 / (1/m + (arm x direction)^2 / I)``; a quarter
        of its mass across the end of a rod, all of it along the rod or at the centre. Joined
        to a chain, the element only drags more mass along."""
        moment = arm[:, 0] * direction[:, 1] - arm[:, 1] * direction[:, 0]
        return 1.0 / (1.0 / self.masses[element] + moment**2 / self.inertias[element])

    def _contact_points(
        self, i: NDArray, j: NDArray, ends: NDArray, distance: NDArray, line: NDArray, abreast: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """The contacts of the overlapping pairs (element ``i``, segment ``j``): element,
        point on the element's surface, unit normal (from the wall) and depth of each.

        A pair touches where an end of the element's axis is within its radius of the
        segment, and where an end of the segment is within it of the axis, between the
        axis's ends: a link lying along a wall touches it at both its ends, and a wall's
        free end poking into a link's side touches it there. A pair whose axis crossed
        the segment's line (or the segment) touches at the axis's deepest end, pushed back
        to the side it came from.
        """
        r = self.radii[i]
        assert self.sides is not None  # forces remembers them first
        sides = self.sides[i, j]
        wall_normal = sides[:, None] * self.normals[j]
        seg = self.segments[j]
        crossed = (distance[i, j] <= _EPS) | ((sides * line[i, j] < 0) & abreast[i, j])
        tail, head = ends[i, 0:2], ends[i, 2:4]
        elements, points, normals, depths = [], [], [], []

        def add(mask, axis_point, normal, depth):
            keep = mask & (depth > 0)
            elements.append(i[keep])
            normals.append(normal[keep])
            depths.append(depth[keep])
            points.append(axis_point[keep] - r[keep, None] * normal[keep])  # on the element's surface

        # crossed: the deepest end of the axis, measured from the line on the side it came from
        beyond = np.column_stack([np.einsum("pk,pk->p", e - seg[:, 0:2], wall_normal) for e in (tail, head)])
        deeper = np.argmin(beyond, axis=1)
        add(crossed, np.where(deeper[:, None] == 0, tail, head), wall_normal, r - beyond[np.arange(len(i)), deeper])
        free = ~crossed
        # the axis's ends against the segment; a polyline's joint belongs to the segment that starts there
        for end in (tail, head):
            u, nearest = _nearest_on_segments(end, seg[:, 0:2], seg[:, 2:4])
            normal, gap = _unit(end - nearest, wall_normal)
            add(free & ~((u >= 1.0) & self.continued[j]), end, normal, r - gap)
        # the segment's ends against the axis, strictly between the axis's ends
        for vertex, counted in ((seg[:, 0:2], np.ones(len(j), dtype=bool)), (seg[:, 2:4], ~self.continued[j])):
            s, nearest = _nearest_on_segments(vertex, tail, head)
            normal, gap = _unit(nearest - vertex, wall_normal)
            add(free & counted & (s > 0.0) & (s < 1.0), nearest, normal, r - gap)
        return np.concatenate(elements), np.concatenate(points), np.concatenate(normals), np.concatenate(depths)


def _nearest_on_segments(p: NDArray, a: NDArray, b: NDArray) -> tuple[NDArray, NDArray]:
    """Row by row, the parameter in [0, 1] and the point of segment ``a``-``b`` nearest ``p``."""
    d = b - a
    length2 = np.einsum("pk,pk->p", d, d)
    u = np.clip(np.einsum("pk,pk->p", p - a, d) / np.maximum(length2, _EPS), 0.0, 1.0)
    return u, a + u[:, None] * d


def _unit(v: NDArray, fallback: NDArray) -> tuple[NDArray, NDArray]:
    """Row by row, ``v``'s direction (``fallback`` where it is nil) and length."""
    length = np.hypot(v[:, 0], v[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        direction = np.where(length[:, None] > _EPS, v / length[:, None], fallback)
    return direction, length

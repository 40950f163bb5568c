"""Distance sensing against wall segments (report section 2.4), vectorised over rays and segments.

A sensor is a ray from a point ``p`` along a unit direction ``r`` with a maximum range;
its reading is the distance to the first wall segment it meets, or the range when it
meets none within it. A segment from ``q`` to ``q + s`` is met at ``p + t r = q + u s``
with ``t >= 0`` and ``0 <= u <= 1`` (ends included, so the joint of two consecutive
segments of a polyline is no gap). A ray along a segment's own line meets it at its
nearer end, or at once (``t = 0``) when it starts on it; a ray parallel to a segment but
off its line never meets it.

Sensor pairs (``pair_rays``) sit on link centres and aim at ``+alpha`` (left, counter-
clockwise from the link axis ``e_i``, towards ``n_i``) and ``-alpha`` (right).

The body's clearance (``body_clearance``) is the least distance between any link, taken
as its axis segment of the link's length thickened by half its width, and any wall
segment; it is zero or negative when the body touches or crosses a wall.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

_EPS = 1e-12


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def ray_distances(origins: ArrayLike, directions: ArrayLike, segments: ArrayLike, max_range: ArrayLike) -> NDArray:
    """Distance along each ray to the nearest segment, capped at its range.

    origins, directions: (R, 2), directions of unit length; segments: (M, 4) rows
    ``x1, y1, x2, y2``; max_range: scalar or (R,). Returns (R,).
    """
    p = np.asarray(origins, dtype=float).reshape(-1, 2)
    r = np.asarray(directions, dtype=float).reshape(-1, 2)
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    rng = np.broadcast_to(np.asarray(max_range, dtype=float), (len(p),)).astype(float)
    if len(seg) == 0 or len(p) == 0:
        return rng.copy()
    px, py = p[:, 0:1], p[:, 1:2]  # (R, 1)
    rx, ry = r[:, 0:1], r[:, 1:2]
    qx, qy = seg[None, :, 0], seg[None, :, 1]  # (1, M)
    sx, sy = seg[None, :, 2] - qx, seg[None, :, 3] - qy
    wx, wy = qx - px, qy - py  # (R, M): from the sensor to the segment start
    denom = _cross(rx, ry, sx, sy)
    slen = np.hypot(sx, sy)
    scale = np.maximum(slen, np.hypot(wx, wy)) + 1.0
    crossing = np.abs(denom) > _EPS * slen
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(wx, wy, sx, sy) / denom
        u = _cross(wx, wy, rx, ry) / denom
    tol = 1e-12
    hit = crossing & (t >= -tol) & (u >= -tol) & (u <= 1 + tol)
    t_hit = np.where(hit, np.maximum(t, 0.0), np.inf)
    # a ray along the segment's own line: the nearer end ahead, or 0 when it starts on it
    collinear = ~crossing & (np.abs(_cross(wx, wy, rx, ry)) <= 1e-12 * scale)
    if np.any(collinear):
        t0 = wx * rx + wy * ry
        t1 = (wx + sx) * rx + (wy + sy) * ry
        near, far = np.minimum(t0, t1), np.maximum(t0, t1)
        t_col = np.where(collinear & (far >= -tol), np.maximum(near, 0.0), np.inf)
        t_hit = np.minimum(t_hit, t_col)
    d = t_hit.min(axis=1)
    return np.minimum(d, rng)


def pair_rays(
    x: ArrayLike, y: ArrayLike, theta: ArrayLike, links: ArrayLike, angles: ArrayLike
) -> tuple[NDArray, NDArray, NDArray]:
    """Origins (P, 2) and the left and right unit directions (P, 2) of P sensor pairs.

    ``links`` holds the 0-based link of each pair, ``angles`` its +/- aiming angle (rad)
    from the link axis.
    """
    links = np.asarray(links, dtype=int)
    a = np.asarray(angles, dtype=float)
    th = np.asarray(theta, dtype=float)[links]
    origins = np.column_stack((np.asarray(x, dtype=float)[links], np.asarray(y, dtype=float)[links]))
    left = np.column_stack((np.cos(th + a), np.sin(th + a)))
    right = np.column_stack((np.cos(th - a), np.sin(th - a)))
    return origins, left, right


def point_segment_distances(points: ArrayLike, segments: ArrayLike) -> NDArray:
    """Distance of each point (P, 2) to each segment (M, 4): shape (P, M)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    ax, ay = seg[None, :, 0], seg[None, :, 1]
    dx, dy = seg[None, :, 2] - ax, seg[None, :, 3] - ay
    wx, wy = pts[:, 0:1] - ax, pts[:, 1:2] - ay
    length2 = dx * dx + dy * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(length2 > 0, (wx * dx + wy * dy) / length2, 0.0)
    u = np.clip(u, 0.0, 1.0)
    return np.hypot(wx - u * dx, wy - u * dy)


def signed_polyline_distance(point: ArrayLike, polyline: ArrayLike) -> float:
    """Distance (m) of ``point`` from the polyline (n, 2), positive to the polyline's left
    (the side its direction of travel turns counter-clockwise to)."""
    p = np.asarray(point, dtype=float).reshape(2)
    line = np.asarray(polyline, dtype=float)
    segments = np.hstack((line[:-1], line[1:]))
    d = point_segment_distances(p, segments)[0]
    k = int(np.argmin(d))
    (ax, ay), (bx, by) = line[k], line[k + 1]
    side = _cross(bx - ax, by - ay, p[0] - ax, p[1] - ay)
    return float(d[k]) if side >= 0 else -float(d[k])


def segment_distances(a: ArrayLike, b: ArrayLike) -> NDArray:
    """Least distance between each segment of ``a`` (N, 4) and each of ``b`` (M, 4): (N, M).

    Zero where they intersect; otherwise the least of the four end-to-segment distances.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    n, m = len(a), len(b)
    # both ends of every segment of a against b, and of b against a: two calls, not four
    ends_a = point_segment_distances(a.reshape(-1, 2), b).reshape(n, 2, m).min(axis=1)
    ends_b = point_segment_distances(b.reshape(-1, 2), a).reshape(m, 2, n).min(axis=1).T
    d = np.minimum(ends_a, ends_b)
    # proper intersection: each segment's ends on opposite sides of the other's line
    ax, ay = a[:, None, 0], a[:, None, 1]
    adx, ady = a[:, None, 2] - ax, a[:, None, 3] - ay
    bx, by = b[None, :, 0], b[None, :, 1]
    bdx, bdy = b[None, :, 2] - bx, b[None, :, 3] - by
    s1 = _cross(adx, ady, bx - ax, by - ay)
    s2 = _cross(adx, ady, bx + bdx - ax, by + bdy - ay)
    s3 = _cross(bdx, bdy, ax - bx, ay - by)
    s4 = _cross(bdx, bdy, ax + adx - bx, ay + ady - by)
    crossing = (s1 * s2 < 0) & (s3 * s4 < 0)
    return np.where(crossing, 0.0, d)


def link_segments(x: ArrayLike, y: ArrayLike, theta: ArrayLike, lengths: ArrayLike) -> NDArray:
    """Each link's axis as a segment (N, 4), centre +/- half its length along ``e_i``."""
    x, y, th = (np.asarray(v, dtype=float) for v in (x, y, theta))
    half = 0.5 * np.asarray(lengths, dtype=float)
    ex, ey = half * np.cos(th), half * np.sin(th)
    return np.column_stack((x - ex, y - ey, x + ex, y + ey))


def body_clearance(
    x: ArrayLike, y: ArrayLike, theta: ArrayLike, lengths: ArrayLike, widths: ArrayLike, segments: ArrayLike
) -> tuple[float, int]:
    """Least distance between the body and the walls (m), and the 0-based link it is at.

    Each link is its axis segment thickened by half its width; <= 0 means contact.
    """
    seg = np.asarray(segments, dtype=float).reshape(-1, 4)
    if len(seg) == 0:
        return float("inf"), 0
    d = segment_distances(link_segments(x, y, theta, lengths), seg).min(axis=1)
    d = d - 0.5 * np.asarray(widths, dtype=float)
    k = int(np.argmin(d))
    return float(d[k]), k

"""Planar geometry of vehicle footprints (pure numpy).

Conventions used everywhere in the package:

* A *pose* is ``(x_m, y_m, heading_rad)`` of a rectangle's **centre**, heading counter-clockwise from +x.
* A *size* is ``(length_m, width_m)``.
* SUMO reports the **front bumper** centre and a **compass angle** in degrees (0 = north = +y,
  clockwise). :func:`compass_to_heading`, :func:`front_to_centre` and their inverses convert; they are the
  only place those conventions are defined (the libsumo boundary runs scalar copies of them, tested bit
  for bit against these).

Every function accepts arrays and broadcasts over leading dimensions, so a whole trajectory is judged in
one call. :func:`footprint_series` judges a trial's two footprint series at once, compiled where numba is
available (:data:`lavqa_sumo.core.jit.JIT`), with the same bits as :func:`rectangles_overlap` and
:func:`rectangles_distance` (a test checks it).
"""

from __future__ import annotations

import math

import numpy as np

from lavqa_sumo.core.jit import JIT, njit

__all__ = [
    "footprint_series",
    "compass_to_heading",
    "heading_to_compass",
    "front_to_centre",
    "centre_to_front",
    "rectangle_corners",
    "rectangles_overlap",
    "rectangles_distance",
    "signed_rectangles_distance",
    "corridor_rectangles",
    "first_corridor_overlap",
]


def compass_to_heading(angle_deg):
    """SUMO compass angle [deg] (0 = +y, clockwise) -> math heading [rad] in (-pi, pi]."""
    h = np.radians(90.0 - np.asarray(angle_deg, dtype=float))
    return np.arctan2(np.sin(h), np.cos(h))


def heading_to_compass(heading_rad):
    """Math heading [rad] -> SUMO compass angle [deg] in [0, 360)."""
    return np.mod(90.0 - np.degrees(np.asarray(heading_rad, dtype=float)), 360.0)


def front_to_centre(x_front_m, y_front_m, heading_rad, length_m):
    """Front-bumper centre -> rectangle centre, by moving half a length back along the heading."""
    half = 0.5 * np.asarray(length_m, dtype=float)
    return (
        np.asarray(x_front_m, dtype=float) - half * np.cos(heading_rad),
        np.asarray(y_front_m, dtype=float) - half * np.sin(heading_rad),
    )


def centre_to_front(x_m, y_m, heading_rad, length_m):
    """Rectangle centre -> front-bumper centre (inverse of :func:`front_to_centre`)."""
    half = 0.5 * np.asarray(length_m, dtype=float)
    return (
        np.asarray(x_m, dtype=float) + half * np.cos(heading_rad),
        np.asarray(y_m, dtype=float) + half * np.sin(heading_rad),
    )


def rectangle_corners(pose, size):
    """Corners of oriented rectangles.

    Parameters
    ----------
    pose : array_like, shape (..., 3)
        Centre ``(x_m, y_m, heading_rad)``.
    size : array_like, shape (..., 2)
        ``(length_m, width_m)``.

    Returns
    -------
    ndarray, shape (..., 4, 2)
        Corners counter-clockwise: front-left, rear-left, rear-right, front-right.
    """
    pose = np.asarray(pose, dtype=float)
    size = np.asarray(size, dtype=float)
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    hl, hw = 0.5 * size[..., 0], 0.5 * size[..., 1]
    # local corner offsets (front-left, rear-left, rear-right, front-right)
    lx = np.stack([hl, -hl, -hl, hl], axis=-1)
    ly = np.stack([hw, hw, -hw, -hw], axis=-1)
    x = pose[..., 0, None] + c[..., None] * lx - s[..., None] * ly
    y = pose[..., 1, None] + s[..., None] * lx + c[..., None] * ly
    return np.stack([x, y], axis=-1)


def _axes(heading):
    c, s = np.cos(heading), np.sin(heading)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], axis=-2)  # (..., 2, 2)


def rectangles_overlap(pose_a, size_a, pose_b, size_b):
    """Whether two oriented rectangles overlap (touching counts), by the separating-axis theorem.

    Broadcasts over leading dimensions; returns a bool array of the broadcast shape.
    """
    ca = rectangle_corners(pose_a, size_a)
    cb = rectangle_corners(pose_b, size_b)
    ca, cb = np.broadcast_arrays(ca, cb)
    pa = np.asarray(pose_a, dtype=float)
    pb = np.asarray(pose_b, dtype=float)
    axes = np.concatenate(np.broadcast_arrays(_axes(pa[..., 2]), _axes(pb[..., 2])), axis=-2)  # (...,4,2)
    proj_a = np.einsum("...ij,...kj->...ik", axes, ca)  # (..., 4 axes, 4 corners)
    proj_b = np.einsum("...ij,...kj->...ik", axes, cb)
    separated = (proj_a.max(-1) < proj_b.min(-1)) | (proj_b.max(-1) < proj_a.min(-1))
    return ~separated.any(-1)


def _point_segment_distance(p, a, b):
    """Distance from points p (..., P, 2) to segments a->b (..., S, 2); returns (..., P, S)."""
    ab = b - a
    ap = p[..., :, None, :] - a[..., None, :, :]
    denom = np.maximum(np.einsum("...sj,...sj->...s", ab, ab), 1e-18)
    t = np.clip(np.einsum("...psj,...sj->...ps", ap, ab) / denom[..., None, :], 0.0, 1.0)
    closest = a[..., None, :, :] + t[..., None] * ab[..., None, :, :]
    return np.linalg.norm(p[..., :, None, :] - closest, axis=-1)


def rectangles_distance(pose_a, size_a, pose_b, size_b):
    """Euclidean distance [m] between two oriented rectangles; 0 where they overlap.

    For disjoint convex polygons the distance is attained between a vertex of one and an edge of the
    other, so it is the minimum over the 2 x 16 vertex-edge distances.
    """
    ca = rectangle_corners(pose_a, size_a)
    cb = rectangle_corners(pose_b, size_b)
    ca, cb = np.broadcast_arrays(ca, cb)
    ea0, ea1 = ca, np.roll(ca, -1, axis=-2)
    eb0, eb1 = cb, np.roll(cb, -1, axis=-2)
    d = np.minimum(
        _point_segment_distance(ca, eb0, eb1).min(axis=(-1, -2)),
        _point_segment_distance(cb, ea0, ea1).min(axis=(-1, -2)),
    )
    return np.where(rectangles_overlap(pose_a, size_a, pose_b, size_b), 0.0, d)


def signed_rectangles_distance(pose_a, size_a, pose_b, size_b):
    """Signed distance [m] between two oriented rectangles: their Euclidean distance where they are
    apart (:func:`rectangles_distance`), minus their penetration depth where they overlap (the least
    overlap of their projections on the four axes of the separating-axis theorem). The co-author's
    harness scores a predicted step by ``Phi(-d / 0.2 m)`` of this distance (``PredictionSpec.score``).
    Broadcasts over leading dimensions; compiled (:func:`_signed_kernel`) where
    :data:`~lavqa_sumo.core.jit.JIT` and the sizes are one each, else the numpy reference below."""
    if _use_kernel and np.ndim(size_a) == 1 and np.ndim(size_b) == 1:
        pa, pb = np.broadcast_arrays(np.asarray(pose_a, dtype=float), np.asarray(pose_b, dtype=float))
        shape = pa.shape[:-1]
        out = np.empty(int(np.prod(shape)))
        (la, wa), (lb, wb) = (float(v) for v in size_a), (float(v) for v in size_b)
        _signed_kernel(
            np.ascontiguousarray(pa.reshape(-1, 3)), la, wa, np.ascontiguousarray(pb.reshape(-1, 3)), lb, wb, out
        )
        return out.reshape(shape)
    return _signed_distance_numpy(pose_a, size_a, pose_b, size_b)


def _signed_distance_numpy(pose_a, size_a, pose_b, size_b):
    """:func:`signed_rectangles_distance` in numpy (the reference of :func:`_signed_kernel`)."""
    ca = rectangle_corners(pose_a, size_a)
    cb = rectangle_corners(pose_b, size_b)
    ca, cb = np.broadcast_arrays(ca, cb)
    pa = np.asarray(pose_a, dtype=float)
    pb = np.asarray(pose_b, dtype=float)
    axes = np.concatenate(np.broadcast_arrays(_axes(pa[..., 2]), _axes(pb[..., 2])), axis=-2)  # (...,4,2)
    proj_a = np.einsum("...ij,...kj->...ik", axes, ca)
    proj_b = np.einsum("...ij,...kj->...ik", axes, cb)
    overlap = np.minimum(proj_a.max(-1), proj_b.max(-1)) - np.maximum(proj_a.min(-1), proj_b.min(-1))  # (..., 4)
    depth = overlap.min(-1)
    apart = depth < 0
    out = -depth  # inside: minus the penetration depth
    if apart.any():
        out = np.where(apart, rectangles_distance(pose_a, size_a, pose_b, size_b), out)
    return out


def corridor_rectangles(lanes):
    """The lanes ``(shape (N, 2), width_m)`` as oriented rectangles, one per segment of each lane's centre
    line, as wide as the lane: ``(poses (S, 3), sizes (S, 2))`` (centre, heading, length, width)."""
    poses, sizes = [], []
    for shape, width in lanes:
        pts = np.asarray(shape, dtype=float)
        a, b = pts[:-1], pts[1:]
        d = b - a
        length = np.hypot(d[:, 0], d[:, 1])
        keep = length > 1e-9
        mid = 0.5 * (a + b)[keep]
        poses.append(np.column_stack([mid, np.arctan2(d[keep, 1], d[keep, 0])]))
        sizes.append(np.column_stack([length[keep], np.full(int(keep.sum()), float(width))]))
    if not poses:
        return np.zeros((0, 3)), np.zeros((0, 2))
    return np.concatenate(poses), np.concatenate(sizes)


def first_corridor_overlap(poses, size, lanes) -> int | None:
    """The first index of ``poses`` (K, 3) at which a rectangle of ``size`` overlaps the corridor of
    ``lanes`` (their centre lines, each as wide as its lane), or None if it never does."""
    poses = np.asarray(poses, dtype=float)
    seg_pose, seg_size = corridor_rectangles(lanes)
    if poses.shape[0] == 0 or seg_pose.shape[0] == 0:
        return None
    hit = rectangles_overlap(poses[:, None, :], np.asarray(size, dtype=float), seg_pose[None], seg_size[None])
    k = np.flatnonzero(hit.any(axis=1))
    return int(k[0]) if k.size else None


@njit
def _corners_into(x, y, h, length, width, cx, cy):  # pragma: no cover - compiled
    """:func:`rectangle_corners` of one pose into cx, cy (4,), the same operations in the same order."""
    c, s = math.cos(h), math.sin(h)
    hl, hw = 0.5 * length, 0.5 * width
    lx0, lx1, lx2, lx3 = hl, -hl, -hl, hl
    ly0, ly1, ly2, ly3 = hw, hw, -hw, -hw
    cx[0], cy[0] = x + c * lx0 - s * ly0, y + s * lx0 + c * ly0
    cx[1], cy[1] = x + c * lx1 - s * ly1, y + s * lx1 + c * ly1
    cx[2], cy[2] = x + c * lx2 - s * ly2, y + s * lx2 + c * ly2
    cx[3], cy[3] = x + c * lx3 - s * ly3, y + s * lx3 + c * ly3
    return c, s


@njit
def _vertex_edge_min(px, py, ax, ay):  # pragma: no cover - compiled
    """Smallest distance from the points (px, py) (4,) to the edges a[k] -> a[k + 1] of the rectangle (ax, ay)
    (:func:`_point_segment_distance`'s arithmetic)."""
    best = math.inf
    for k in range(4):
        n = k + 1 if k < 3 else 0
        abx, aby = ax[n] - ax[k], ay[n] - ay[k]
        denom = max(abx * abx + aby * aby, 1e-18)
        for p in range(4):
            apx, apy = px[p] - ax[k], py[p] - ay[k]
            t = min(max((apx * abx + apy * aby) / denom, 0.0), 1.0)
            dx, dy = px[p] - (ax[k] + t * abx), py[p] - (ay[k] + t * aby)
            d = math.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
    return best


@njit
def _sat_depth(ca, sa, cb, sb, ax, ay, bx, by):  # pragma: no cover - compiled
    """The least overlap of two rectangles' projections on their four axes (corners ``a``, ``b``, headings'
    cosines and sines): negative where an axis separates them (the separating-axis theorem)."""
    depth = math.inf
    for axis in range(4):
        if axis == 0:
            ux, uy = ca, sa
        elif axis == 1:
            ux, uy = -sa, ca
        elif axis == 2:
            ux, uy = cb, sb
        else:
            ux, uy = -sb, cb
        amin, amax, bmin, bmax = math.inf, -math.inf, math.inf, -math.inf
        for j in range(4):
            qa = ux * ax[j] + uy * ay[j]
            qb = ux * bx[j] + uy * by[j]
            amin, amax = min(amin, qa), max(amax, qa)
            bmin, bmax = min(bmin, qb), max(bmax, qb)
        depth = min(depth, min(amax, bmax) - max(amin, bmin))
    return depth


@njit
def _footprint_kernel(pa, la, wa, pb, lb, wb, overlap, distance):  # pragma: no cover - compiled
    ax, ay, bx, by = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    for k in range(pa.shape[0]):
        ca, sa = _corners_into(pa[k, 0], pa[k, 1], pa[k, 2], la, wa, ax, ay)
        cb, sb = _corners_into(pb[k, 0], pb[k, 1], pb[k, 2], lb, wb, bx, by)
        separated = _sat_depth(ca, sa, cb, sb, ax, ay, bx, by) < 0  # an axis with amax < bmin or bmax < amin
        overlap[k] = not separated
        if separated:
            distance[k] = min(_vertex_edge_min(ax, ay, bx, by), _vertex_edge_min(bx, by, ax, ay))
        else:
            distance[k] = 0.0


@njit
def _signed_kernel(pa, la, wa, pb, lb, wb, out):  # pragma: no cover - compiled
    """:func:`signed_rectangles_distance` of the rows of ``pa`` and ``pb`` (K, 3) into ``out`` (K,)."""
    ax, ay, bx, by = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    for k in range(pa.shape[0]):
        ca, sa = _corners_into(pa[k, 0], pa[k, 1], pa[k, 2], la, wa, ax, ay)
        cb, sb = _corners_into(pb[k, 0], pb[k, 1], pb[k, 2], lb, wb, bx, by)
        depth = _sat_depth(ca, sa, cb, sb, ax, ay, bx, by)
        if depth < 0:
            out[k] = min(_vertex_edge_min(ax, ay, bx, by), _vertex_edge_min(bx, by, ax, ay))
        else:
            out[k] = -depth


def footprint_series(pose_a, size_a, pose_b, size_b) -> tuple[np.ndarray, np.ndarray]:
    """``(overlap, distance)`` of two series of rectangles, poses (K, 3) and one size each:
    :func:`rectangles_overlap` and :func:`rectangles_distance` in one pass (compiled where
    :data:`~lavqa_sumo.core.jit.JIT`, else those two functions)."""
    pa = np.ascontiguousarray(pose_a, dtype=float).reshape(-1, 3)
    pb = np.ascontiguousarray(pose_b, dtype=float).reshape(-1, 3)
    if not _use_kernel:
        return rectangles_overlap(pa, size_a, pb, size_b), rectangles_distance(pa, size_a, pb, size_b)
    overlap = np.empty(len(pa), dtype=np.bool_)
    distance = np.empty(len(pa))
    (la, wa), (lb, wb) = (float(v) for v in size_a), (float(v) for v in size_b)
    _footprint_kernel(pa, la, wa, pb, lb, wb, overlap, distance)
    return overlap, distance


_use_kernel = JIT

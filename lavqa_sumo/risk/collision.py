"""Collision probability of an exactly known ego rectangle and a Gaussian obstacle rectangle.

The paper's Definition "Collision Probability", ``P(E ∩ O ≠ ∅)`` for one Gaussian pose, exact up to a
heading quadrature: the Minkowski octagon, the whitened Gaussian's mass on it by Owen's T, the heading
integral split at the kinks (``docs/risk.md``, "Collision probability").
:func:`collision_probability_batch` broadcasts over leading dimensions (horizon steps, modes, map
poses); :func:`collision_probability` is one element of it; :func:`combine_obstacles` combines
obstacles. The numpy code is the reference; a numba-compiled twin of the batch (and of the LICOM's fast
path) at the end of the module runs instead when :data:`lavqa_sumo.core.jit.JIT` (``docs/risk.md``,
"Compiled kernels").
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtr, ndtri, owens_t

from lavqa_sumo.core.jit import JIT, njit, njit_inline

__all__ = [
    "collision_probability",
    "collision_probability_batch",
    "mixture_probabilities",
    "mixture_bounds",
    "mixture_collision_probability",
    "combine_obstacles",
    "minkowski_octagon",
    "gaussian_polygon_mass",
    "HEADING_SPAN_SD",
    "NODES_PER_PIECE",
]

HEADING_SPAN_SD = 4.0
"""Half-width of the heading integral in standard deviations (mass left out, renormalised: 6.3e-5)."""
NODES_PER_PIECE = 2
"""Gauss-Legendre nodes per smooth piece of the heading integral."""
PIECE_WIDTH_PER_SCALE = 1.5
"""Widest piece of the heading integral, in units of the integrand's scale (see ``_integrate``)."""
MIN_PIECE_WIDTH_SD = 0.01
"""Narrowest piece of the heading integral [heading sd] (a near-step in heading, e.g. an almost exact
position with a 0.3 rad heading sd, needs pieces this fine; ordinary cases use one to three pieces)."""
_MIN_HEADING_SD = 1e-7
"""Below this heading sd [rad] the heading is treated as exact (one node at the mean)."""
_JITTER_M2 = 1e-10
"""Added to the conditional position variances [m^2], so an exact position stays computable."""
_OWENS_T_RANGE = 8.7
"""Whitened distance beyond which an edge's Owen's T terms are below 1e-17 and skipped."""
_FAR_SD = 9.0
"""An obstacle whose mean is this many position sd beyond touching range has P < 1e-18, taken as 0."""
_ZERO_SD = 9.0
"""An element whose every node's conditional mean is this many whitened sd from its octagon has an integral of
exactly 0 (beyond ``_OWENS_T_RANGE`` every edge is skipped): :func:`_element` returns 0 without it
(:func:`_whitened_gap`)."""
_HALF_PI = 0.5 * np.pi
_TWO_PI = 2.0 * np.pi
_NEXT = np.array([1, 2, 3, 4, 5, 6, 7, 0])
_GL_X, _GL_W = np.polynomial.legendre.leggauss(NODES_PER_PIECE)


def minkowski_octagon(phi, ego_size, obstacle_size):
    """Obstacle-centre offsets (ego frame) at which the rectangles overlap, for relative heading ``phi``.

    The Minkowski sum of the ego rectangle (heading 0, centred at the origin) and the obstacle rectangle
    rotated by ``phi``: a convex, centrally symmetric octagon (edges of zero length where sides are
    parallel). ``phi`` (...,), sizes (..., 2) -> vertices (..., 8, 2), counter-clockwise.
    """
    phi = np.asarray(phi, dtype=float)
    ego_size = np.asarray(ego_size, dtype=float)
    obstacle_size = np.asarray(obstacle_size, dtype=float)
    shape = np.broadcast_shapes(phi.shape, ego_size.shape[:-1], obstacle_size.shape[:-1])
    vx, vy = _octagon(
        np.broadcast_to(phi, shape).ravel(),
        np.broadcast_to(ego_size[..., 0], shape).ravel(),
        np.broadcast_to(ego_size[..., 1], shape).ravel(),
        np.broadcast_to(obstacle_size[..., 0], shape).ravel(),
        np.broadcast_to(obstacle_size[..., 1], shape).ravel(),
    )
    return np.stack([vx, vy], axis=-1).reshape(shape + (8, 2))


# vertex k of the octagon is (sum of the edges before k) - (half the first four edges): coefficients of
# the first four edges e0..e3 (the other four are their negatives)
_VERTEX_COEF = np.array(
    [
        [-0.5, -0.5, -0.5, -0.5],
        [0.5, -0.5, -0.5, -0.5],
        [0.5, 0.5, -0.5, -0.5],
        [0.5, 0.5, 0.5, -0.5],
        [0.5, 0.5, 0.5, 0.5],
        [-0.5, 0.5, 0.5, 0.5],
        [-0.5, -0.5, 0.5, 0.5],
        [-0.5, -0.5, -0.5, 0.5],
    ]
).T  # (4, 8)


def _octagon(phi, le, we, lo, wo):
    """Vertex coordinates (N, 8) x, y of the Minkowski octagon (see :func:`minkowski_octagon`).

    The edges in order of direction are e0 = (le, 0), e1 = lo (cos p, sin p), e2 = (0, we),
    e3 = wo (-sin p, cos p) and their negatives, with p = phi mod pi/2 (a rectangle turned by pi/2 is
    itself with its sides swapped).
    """
    k = np.floor(phi / _HALF_PI)
    p = phi - k * _HALF_PI
    odd = np.mod(k, 2.0) == 1.0
    lo, wo = np.where(odd, wo, lo), np.where(odd, lo, wo)
    cp, sp = np.cos(p), np.sin(p)
    n = phi.shape[0]
    ex = np.zeros((n, 4))
    ey = np.zeros((n, 4))
    ex[:, 0] = le
    ex[:, 1] = lo * cp
    ex[:, 3] = -wo * sp
    ey[:, 1] = lo * sp
    ey[:, 2] = we
    ey[:, 3] = wo * cp
    return ex @ _VERTEX_COEF, ey @ _VERTEX_COEF


def _edge_mass(wx, wy, prune=True, h_range=_OWENS_T_RANGE):
    """Standard bivariate normal mass of the convex polygon with whitened vertices (N, V), summed by edge.

    Fanning the polygon into triangles from the mean (the origin), each edge contributes
    ``sign(h) [M(|h|, t2) - M(|h|, t1)]`` with ``M(h, t) = atan(t / h) / (2 pi) - T(h, t / h)``, ``h``
    the signed distance of the origin from the edge's line and ``t1, t2`` the ends' positions along it
    from the foot of the perpendicular. The angle terms sum to the winding number (1 if the mean is
    inside, else 0), so ``mass = [inside] - sum_e sign(h) (T(|h|, t2/|h|) - T(|h|, t1/|h|))``; and
    ``T(h, a) < exp(-h^2 / 2) / 4`` is below 1e-17 beyond ``h = 8.7``, so only edges near the mean
    need Owen's T. ``prune`` skips the far ones (worth its indexing cost on large batches); ``h_range``
    is where "far" begins (a smaller one trades accuracy, ``T < exp(-h_range^2 / 2) / 4``, for speed). With a
    smaller ``h_range`` an edge is also skipped when all of it is that far from the mean: its term is the
    mass beyond it within an angle below pi, ``< exp(-h_range^2 / 2) / 2`` (the LICOM's fast path).
    """
    nxt = _NEXT if wx.shape[1] == 8 else np.roll(np.arange(wx.shape[1]), -1)
    dx = wx[:, nxt] - wx
    dy = wy[:, nxt] - wy
    length = np.sqrt(dx * dx + dy * dy)
    inv = 1.0 / (length + 1e-300)  # a zero-length edge gives u = 0, hence h = t = 0 and no contribution
    h = (dy * wx - dx * wy) * inv  # > 0: the mean is on the inner side of this edge
    t1 = (dx * wx + dy * wy) * inv
    inside = h.min(axis=1) >= 0
    if prune:
        near = np.abs(h) < h_range
        if h_range < _OWENS_T_RANGE:
            t2 = t1 + length
            near &= h * h + np.where(t1 > 0, t1 * t1, np.where(t2 < 0, t2 * t2, 0.0)) < h_range * h_range
        rows, cols = np.nonzero(near)
        hs = h[rows, cols]
        ah = np.maximum(np.abs(hs), 1e-12)
        a1 = t1[rows, cols] / ah
        a2 = a1 + length[rows, cols] / ah
        corr = np.copysign(1.0, hs) * (owens_t(ah, a2) - owens_t(ah, a1))
        return inside - np.bincount(rows, weights=corr, minlength=h.shape[0])
    ah = np.maximum(np.abs(h), 1e-12)
    corr = np.copysign(1.0, h) * (owens_t(ah, (t1 + length) / ah) - owens_t(ah, t1 / ah))
    return inside - corr.sum(axis=1)


def _whitened_mass(vx, vy, mx, my, cxx, cxy, cyy, prune=True, h_range=_OWENS_T_RANGE):
    """Mass of N((mx, my), [[cxx, cxy], [cxy, cyy]]) on polygons with vertices (N, V).

    The means are (N,) arrays; the covariance entries (N,) arrays or floats shared by all N.
    """
    l11 = np.sqrt(cxx + _JITTER_M2)
    l21 = cxy / l11
    l22 = np.sqrt(np.maximum(cyy + _JITTER_M2 - l21 * l21, _JITTER_M2))
    if np.ndim(l11):
        l11, l21, l22 = l11[:, None], l21[:, None], l22[:, None]
    wx = (vx - mx[:, None]) / l11
    wy = (vy - my[:, None] - l21 * wx) / l22
    return _edge_mass(wx, wy, prune, h_range)


def gaussian_polygon_mass(vertices, mean, cov):
    """Mass of ``N(mean, cov)`` on a convex polygon (counter-clockwise ``vertices`` (..., V, 2)), exact.

    Whitening keeps the polygon convex; the mass is the signed sum over edges of the triangles fanned
    from the mean, each ``atan(t/h)/(2 pi) - T(h, t/h)`` with Owen's T (Owen 1956).
    """
    vertices = np.asarray(vertices, dtype=float)
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    shape = np.broadcast_shapes(vertices.shape[:-2], mean.shape[:-1], cov.shape[:-2])
    v = np.broadcast_to(vertices, shape + vertices.shape[-2:]).reshape(-1, vertices.shape[-2], 2)
    m = np.broadcast_to(mean, shape + (2,)).reshape(-1, 2)
    c = np.broadcast_to(cov, shape + (2, 2)).reshape(-1, 2, 2)
    mass = _whitened_mass(v[..., 0], v[..., 1], m[:, 0], m[:, 1], c[:, 0, 0], c[:, 0, 1], c[:, 1, 1])
    return np.clip(mass, 0.0, 1.0).reshape(shape)


def _integrate(mu_phi, sd, scale, mx, my, kx, ky, cxx, cxy, cyy, le, we, lo, wo):
    """Collision probability per element from its ego-frame Gaussian (all arguments (B,) arrays).

    The heading (relative to the ego, mean ``mu_phi``, sd ``sd``) is integrated over mean +-
    ``HEADING_SPAN_SD`` sd, cut at the kinks (multiples of pi/2), each segment between them cut into
    equal pieces no wider than ``PIECE_WIDTH_PER_SCALE * scale`` sd, where ``scale`` is how many heading sd
    change the integrand by about one conditional position sd; each piece gets ``NODES_PER_PIECE``
    Gauss-Legendre nodes in probability space ``u = Phi(z)``.
    Given a node's heading offset ``d`` the centre is N((mx + kx d, my + ky d), [[cxx, cxy], [cxy,
    cyy]]) and its mass on that heading's octagon is exact.
    """
    b = mu_phi.shape[0]
    span = HEADING_SPAN_SD
    exact = sd < _MIN_HEADING_SD
    sd1 = np.where(exact, 1.0, sd)
    width = np.where(exact, 2 * span, np.clip(PIECE_WIDTH_PER_SCALE * scale, MIN_PIECE_WIDTH_SD, 2 * span))
    # hard breakpoints (in sd from the mean): the ends and the kinks between them, ascending
    j_lo = np.ceil((mu_phi - span * sd1) / _HALF_PI)
    j_hi = np.floor((mu_phi + span * sd1) / _HALF_PI)
    n_kink = np.where(exact, 0, np.maximum(j_hi - j_lo + 1, 0)).astype(np.int64)
    counts = n_kink + 2
    elem = np.repeat(np.arange(b), counts)
    local = np.arange(elem.shape[0]) - np.repeat(np.cumsum(counts) - counts, counts)
    kink_z = ((j_lo[elem] + local - 1) * _HALF_PI - mu_phi[elem]) / sd1[elem]
    hard = np.where(local == 0, -span, np.where(local == counts[elem] - 1, span, np.clip(kink_z, -span, span)))
    # each segment between hard breakpoints is cut into equal pieces no wider than the element's width
    same = elem[:-1] == elem[1:]
    se, sa, sb = elem[:-1][same], hard[:-1][same], hard[1:][same]
    m = np.ceil((sb - sa) / width[se]).astype(np.int64)
    ps = np.repeat(np.arange(se.shape[0]), m)
    i = np.arange(ps.shape[0]) - np.repeat(np.cumsum(m) - m, m)
    step = (sb - sa)[ps] / m[ps]
    za, zb = sa[ps] + i * step, sa[ps] + (i + 1) * step
    keep = zb > za
    pe = se[ps][keep]
    ua, ub = ndtr(za[keep]), ndtr(zb[keep])
    du = (ub - ua) / (ndtr(span) - ndtr(-span))
    u = (ua[:, None] + (ub - ua)[:, None] * (0.5 * (_GL_X + 1.0))).ravel()
    w = (du[:, None] * (0.5 * _GL_W)).ravel()
    ne = np.repeat(pe, NODES_PER_PIECE)
    off = np.where(exact[ne], 0.0, sd1[ne] * ndtri(u))
    vx, vy = _octagon(mu_phi[ne] + off, le[ne], we[ne], lo[ne], wo[ne])
    mass = _whitened_mass(vx, vy, mx[ne] + kx[ne] * off, my[ne] + ky[ne] * off, cxx[ne], cxy[ne], cyy[ne])
    return np.clip(np.bincount(ne, weights=w * mass, minlength=b), 0.0, 1.0)


def _ego_frame(ex, ey, eh, mx_w, my_w, mh, sxx, sxy, syy, sxh, syh, xp):
    """Per-element inputs of :func:`_integrate` from world-frame poses and covariance.

    ``xp`` is ``numpy`` for arrays or ``math`` for floats (the scalar path avoids numpy's overhead).
    """
    ch, sh = xp.cos(eh), xp.sin(eh)
    dx, dy = mx_w - ex, my_w - ey
    mx, my = ch * dx + sh * dy, -sh * dx + ch * dy
    rxx = ch * ch * sxx + 2 * ch * sh * sxy + sh * sh * syy
    ryy = sh * sh * sxx - 2 * ch * sh * sxy + ch * ch * syy
    rxy = (ch * ch - sh * sh) * sxy + ch * sh * (syy - sxx)
    gx, gy = ch * sxh + sh * syh, -sh * sxh + ch * syh  # cov(position, heading) in the ego frame
    return mx, my, rxx, rxy, ryy, gx, gy, mh - eh


def _condition(rxx, rxy, ryy, gx, gy, var_h, lo, wo, sqrt, where, maximum, hypot):
    """Position given heading: gain, conditional covariance, and the integrand's heading scale."""
    pos = var_h > 0
    safe = where(pos, var_h, 1.0)
    kx, ky = where(pos, gx / safe, 0.0), where(pos, gy / safe, 0.0)
    cxx, cxy, cyy = rxx - kx * gx, rxy - kx * gy, ryy - ky * gy
    sd = sqrt(maximum(var_h, 0.0))
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    sd_min = sqrt(maximum(0.5 * tr - sqrt(maximum(0.25 * tr * tr - det, 0.0)), _JITTER_M2))
    # the conditional mean moves |k| per radian, the obstacle's corners half its diagonal per radian
    motion = sd * (hypot(kx, ky) + 0.5 * hypot(lo, wo))
    scale = sd_min / maximum(motion, 1e-300)
    return sd, scale, kx, ky, cxx, cxy, cyy


def collision_probability_batch(ego_pose, ego_size, obstacle_mean, obstacle_cov, obstacle_size):
    """Batched :func:`collision_probability`: broadcasts over leading dimensions.

    Parameters
    ----------
    ego_pose : array_like (..., 3)
        Ego centre ``(x_m, y_m, heading_rad)``, known exactly.
    ego_size : array_like (..., 2)
        ``(length_m, width_m)``.
    obstacle_mean : array_like (..., 3)
        Mean of the obstacle's centre pose.
    obstacle_cov : array_like (..., 3, 3)
        Covariance of ``(x, y, heading)`` (any correlation).
    obstacle_size : array_like (..., 2)

    Returns
    -------
    ndarray (...)
        Probability that the rectangles overlap.
    """
    return _batch(ego_pose, ego_size, obstacle_mean, obstacle_cov, obstacle_size, JIT)


def _batch(ego_pose, ego_size, obstacle_mean, obstacle_cov, obstacle_size, compiled: bool):
    """:func:`collision_probability_batch` by the compiled kernel (``compiled``) or the numpy reference."""
    ego_pose = np.asarray(ego_pose, dtype=float)
    ego_size = np.asarray(ego_size, dtype=float)
    mean = np.asarray(obstacle_mean, dtype=float)
    cov = np.asarray(obstacle_cov, dtype=float)
    obstacle_size = np.asarray(obstacle_size, dtype=float)
    if not compiled:
        return _batch_reference(ego_pose, ego_size, mean, cov, obstacle_size)
    # np.broadcast and a copy by assignment: a tenth of the cost of broadcast_shapes and broadcast_to here
    shape = np.broadcast(ego_pose[..., 0], ego_size[..., 0], mean[..., 0], cov[..., 0, 0], obstacle_size[..., 0]).shape
    b = math.prod(shape)
    p = np.empty(b)
    _batch_kernel(
        _flat(ego_pose, shape, (3,)),
        _flat(ego_size, shape, (2,)),
        _flat(mean, shape, (3,)),
        _flat(cov, shape, (3, 3)),
        _flat(obstacle_size, shape, (2,)),
        _GL_X,
        _GL_W,
        float(HEADING_SPAN_SD),
        float(PIECE_WIDTH_PER_SCALE),
        float(MIN_PIECE_WIDTH_SD),
        float(_OWENS_T_RANGE),
        float(_FAR_SD),
        float(_ZERO_SD),
        p,
    )
    return p.reshape(shape)


def _mixture_args(ego_poses, ego_size, means, covs, obstacle_size):
    """The arguments the mixture kernels share, checked: ``(ep, le, we, m, c9, lo, wo)``."""
    ep = np.ascontiguousarray(ego_poses, dtype=float)
    m = np.ascontiguousarray(means, dtype=float)
    c = np.ascontiguousarray(covs, dtype=float)
    n_modes, n_steps = m.shape[0], m.shape[1]
    if ep.shape != (n_steps, 3) or c.shape != (n_modes, n_steps, 3, 3):
        raise ValueError(f"ego poses {ep.shape}, means {m.shape} and covariances {c.shape} do not match")
    le, we = (float(v) for v in ego_size)
    lo, wo = (float(v) for v in obstacle_size)
    return ep, le, we, m, c.reshape(n_modes, n_steps, 9), lo, wo


def mixture_probabilities(ego_poses, ego_size, means, covs, obstacle_size, steps=None, out=None) -> np.ndarray:
    """:func:`collision_probability_batch` of one obstacle's mixture at the ego's poses, the LICP's case:
    ``ego_poses`` (H, 3), ``means`` (J, H, 3), ``covs`` (J, H, 3, 3); (J, H). ``steps`` (H,) bool: only
    those steps (the others 0, or as they are in ``out``). Compiled: one kernel over the steps and modes,
    nothing broadcast or copied (the same bits as the batch's kernel, a test checks it); else the batch."""
    if not JIT:
        p = collision_probability_batch(np.asarray(ego_poses)[None], ego_size, means, covs, obstacle_size)
        if steps is not None:
            p = np.where(np.asarray(steps, dtype=bool)[None, :], p, 0.0 if out is None else out)
        if out is not None:
            out[...] = p
            return out
        return p
    ep, le, we, m, c9, lo, wo = _mixture_args(ego_poses, ego_size, means, covs, obstacle_size)
    if out is None:
        out = np.zeros(m.shape[:2]) if steps is not None else np.empty(m.shape[:2])
    todo = np.ones(ep.shape[0], dtype=np.bool_) if steps is None else np.asarray(steps, dtype=np.bool_)
    _mixture_kernel(
        ep, le, we, m, c9, lo, wo, _GL_X, _GL_W, float(HEADING_SPAN_SD), float(PIECE_WIDTH_PER_SCALE),
        float(MIN_PIECE_WIDTH_SD), float(_OWENS_T_RANGE), float(_FAR_SD), float(_ZERO_SD), todo, out,
    )  # fmt: skip
    return out


def mixture_bounds(ego_poses, ego_size, means, covs, obstacle_size) -> np.ndarray:
    """Upper bounds (J, H) on :func:`mixture_probabilities`' elements (compiled only), from the whitened
    distance of each element's conditional means to the octagons (:func:`_mixture_bound_kernel`): what
    the LICP's pruning (:func:`lavqa_sumo.risk.licp.licp_from_poses`) skips steps by."""
    ep, le, we, m, c9, lo, wo = _mixture_args(ego_poses, ego_size, means, covs, obstacle_size)
    out = np.empty(m.shape[:2])
    _mixture_bound_kernel(
        ep, le, we, m, c9, lo, wo, float(HEADING_SPAN_SD), float(_OWENS_T_RANGE), float(_FAR_SD), float(_ZERO_SD), out
    )
    return out


def _flat(a, shape, tail):
    """``a`` (float64) broadcast to ``shape + tail``, as a writable C-contiguous (N, prod(tail)) array (one compiled
    signature whatever the caller's layout): a view if it is one already, else a copy."""
    if a.shape == shape + tail and a.flags.c_contiguous and a.flags.writeable:
        return a.reshape(-1, math.prod(tail))
    out = np.empty(shape + tail)
    out[...] = a
    return out.reshape(-1, math.prod(tail))


def _batch_reference(ego_pose, ego_size, mean, cov, obstacle_size):
    """The numpy reference of :func:`collision_probability_batch` (float64 arrays in)."""
    shape = np.broadcast_shapes(
        ego_pose.shape[:-1], ego_size.shape[:-1], mean.shape[:-1], cov.shape[:-2], obstacle_size.shape[:-1]
    )
    b = int(np.prod(shape))
    ep = np.broadcast_to(ego_pose, shape + (3,)).reshape(b, 3)
    es = np.broadcast_to(ego_size, shape + (2,)).reshape(b, 2)
    m = np.broadcast_to(mean, shape + (3,)).reshape(b, 3)
    c = np.broadcast_to(cov, shape + (3, 3)).reshape(b, 9)
    os_ = np.broadcast_to(obstacle_size, shape + (2,)).reshape(b, 2)
    mx, my, rxx, rxy, ryy, gx, gy, mu_phi = _ego_frame(
        ep[:, 0], ep[:, 1], ep[:, 2], m[:, 0], m[:, 1], m[:, 2], c[:, 0], c[:, 1], c[:, 4], c[:, 2], c[:, 5], xp=np
    )
    sd, scale, kx, ky, cxx, cxy, cyy = _condition(
        rxx, rxy, ryy, gx, gy, c[:, 8], os_[:, 0], os_[:, 1], np.sqrt, np.where, np.maximum, np.hypot
    )
    # An overlap needs the centres within the sum of the half-diagonals R; if the mean is farther than
    # R + 9 sd (the largest position sd), P <= Phi(-9) < 1e-18 and the element is skipped as 0.
    reach = 0.5 * (np.hypot(es[:, 0], es[:, 1]) + np.hypot(os_[:, 0], os_[:, 1]))
    tr, det = rxx + ryy, rxx * ryy - rxy * rxy
    sd_max = np.sqrt(np.maximum(0.5 * tr + np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0)), _JITTER_M2))
    active = np.hypot(mx, my) - reach <= _FAR_SD * sd_max
    p = np.zeros(b)
    if active.any():
        a = np.flatnonzero(active)
        p[a] = _integrate(
            mu_phi[a],
            sd[a],
            scale[a],
            mx[a],
            my[a],
            kx[a],
            ky[a],
            cxx[a],
            cxy[a],
            cyy[a],
            es[a, 0],
            es[a, 1],
            os_[a, 0],
            os_[a, 1],
        )
    return p.reshape(shape)


def collision_probability(ego_pose, ego_size, obstacle_mean, obstacle_cov, obstacle_size) -> float:
    """Probability that the ego rectangle and a Gaussian obstacle rectangle overlap.

    The paper's Definition "Collision Probability" for one obstacle and one mode: ``P(E ∩ O ≠ ∅)``.
    One element of :func:`collision_probability_batch`.

    Parameters
    ----------
    ego_pose : (x_m, y_m, heading_rad)
        Centre of the ego rectangle, heading counter-clockwise from +x; known exactly.
    ego_size : (length_m, width_m)
    obstacle_mean : (x_m, y_m, heading_rad)
        Mean of the obstacle's centre pose.
    obstacle_cov : (3, 3)
        Covariance of the obstacle's ``(x, y, heading)``.
    obstacle_size : (length_m, width_m)

    Returns
    -------
    float in [0, 1]
    """
    return float(collision_probability_batch(ego_pose, ego_size, obstacle_mean, obstacle_cov, obstacle_size))


def mixture_collision_probability(ego_pose, ego_size, weights, means, covs, obstacle_size):
    """Collision probability under a Gaussian mixture: ``sum_j w_j P_j`` (paper, Section "Motion Prediction").

    ``weights`` (J,), ``means`` (J, ..., 3), ``covs`` (J, ..., 3, 3); the mode axis is the first; returns
    (...).
    """
    weights = np.asarray(weights, dtype=float)
    p = collision_probability_batch(
        np.asarray(ego_pose)[None], np.asarray(ego_size), means, covs, np.asarray(obstacle_size)
    )
    return np.tensordot(weights, p, axes=(0, 0))


def combine_obstacles(probabilities):
    """Several obstacles: the probability that any collides, ``1 - prod(1 - p_i)`` (independent obstacles).

    ``probabilities``: one array (any shape, all alike) per obstacle, each clipped to [0, 1]; the one
    place LICP (:mod:`lavqa_sumo.risk.licp`) and LICOM (:mod:`lavqa_sumo.risk.licom`) combine obstacles.
    No obstacle gives 0. (The paper keeps only the obstacle closest to the ego:
    ``LICPSpec.closest_only``.)
    """
    none = None
    for p in probabilities:
        q = 1.0 - np.clip(np.asarray(p, dtype=float), 0.0, 1.0)
        none = q if none is None else none * q
    return 0.0 if none is None else np.clip(1.0 - none, 0.0, 1.0)


# ----------------------------------------------------------------------------------------------------------------
# Compiled twin (numba, lavqa_sumo.core.jit): the same arithmetic as the numpy reference above, one element at a
# time, with Owen's T, Phi and its inverse written out (scipy's are not callable from numba). Used when
# lavqa_sumo.core.jit.JIT; tests/test_risk_kernels.py holds it to the reference within 1e-12. Every compiled kernel
# of the risk layer lives in this one file, LICOM's included: numba's on-disk cache is keyed on the file that
# defines a function, so a kernel calling helpers of another file could run a stale build of them.
# ----------------------------------------------------------------------------------------------------------------

_INV_SQRT2 = 1.0 / math.sqrt(2.0)
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)
_INV_2PI = 1.0 / (2.0 * math.pi)
# Acklam's rational approximation of Phi^-1 (central region |p - 1/2| <= 0.475, and the tails)
_NI_A = np.array([-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
                  -3.066479806614716e01, 2.506628277459239e00])  # fmt: skip
_NI_B = np.array([-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
                  -1.328068155288572e01])  # fmt: skip
_NI_C = np.array([-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
                  4.374664141464968e00, 2.938163982698783e00])  # fmt: skip
_NI_D = np.array([7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00])
_OT_INV = np.concatenate([[0.0], 1.0 / np.arange(1.0, 64.0)])
"""1 / k for k = 0 (0) .. 63."""
_OT_TOL = 1e-18
"""Owen's T series stop early once what they leave out is provably below this (absolute)."""

# Owen's T by Patefield and Tandy (2000), "Fast and accurate calculation of Owen's T function", J. Stat. Softw.
# 5(5): their method table (h and a intervals, the method and order of each cell) and their six series (T1-T6).
_OT_H_EDGES = np.array([0.02, 0.06, 0.09, 0.125, 0.26, 0.4, 0.6, 1.6, 1.7, 2.33, 2.4, 3.36, 3.4, 4.8])
_OT_A_EDGES = np.array([0.025, 0.09, 0.15, 0.36, 0.5, 0.9, 0.99999])
_OT_CELL = np.array(
    [
        [0, 0, 1, 12, 12, 12, 12, 12, 12, 12, 12, 15, 15, 15, 8],
        [0, 1, 1, 2, 2, 4, 4, 13, 13, 14, 14, 15, 15, 15, 8],
        [1, 1, 2, 2, 2, 4, 4, 14, 14, 14, 14, 15, 15, 15, 9],
        [1, 1, 2, 4, 4, 4, 4, 6, 6, 15, 15, 15, 15, 15, 9],
        [1, 2, 2, 4, 4, 5, 5, 7, 7, 16, 16, 16, 11, 11, 10],
        [1, 2, 4, 4, 4, 5, 5, 7, 7, 16, 16, 16, 11, 11, 11],
        [1, 2, 3, 3, 5, 5, 7, 7, 16, 16, 16, 16, 16, 11, 11],
        [1, 2, 3, 3, 5, 5, 17, 17, 17, 17, 16, 16, 16, 11, 11],
    ],
    dtype=np.int64,
)
_OT_METHOD = np.array([1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 3, 4, 4, 4, 4, 5, 6], dtype=np.int64)
_OT_ORDER = np.array([2, 3, 4, 5, 7, 10, 12, 18, 10, 20, 30, 0, 4, 7, 8, 20, 0, 0], dtype=np.int64)
# T3: 1 / (1 + x^2) on [-1, 1] as a polynomial in x^2, its Chebyshev series cut after T_40 (computed with mpmath
# at 60 digits, rounded): it is within 1.5e-16 of 1 / (1 + x^2), so T3 (used for h > 3.36) is within
# exp(-3.36^2 / 2) / (2 pi) * 1.5e-16 < 1e-19 of T.
_OT_T3_COEF = np.array(
    [
        0.9999999999999999, -0.9999999999998712, 0.9999999999806775, -0.9999999988450815, 0.9999999633161871,
        -0.9999992837405873, 0.999990618359808, -0.9999126742321399, 0.9993985087856115, -0.9968420254979729,
        0.9870742882121949, -0.9580152235445387, 0.8901514870167915, -0.7652926510930796, 0.5844844294707177,
        -0.3796288563690813, 0.2002302340823029, -0.08130135801822204, 0.023635088328283684, -0.00435243582153753,
        0.0003798896095377731,
    ]
)  # fmt: skip
# T5: the 26-point Gauss-Legendre rule on [-1, 1] folded onto [0, 1] (13 nodes, squared; weights over 2 pi)
_x26, _w26 = np.polynomial.legendre.leggauss(26)
_OT_T5_X2 = np.ascontiguousarray(_x26[_x26 > 0] ** 2)
_OT_T5_W = np.ascontiguousarray(_w26[_x26 > 0] * _INV_2PI)
del _x26, _w26


@njit
def _half_erf(x):
    """Phi(x) - 1/2."""
    return 0.5 * math.erf(x * _INV_SQRT2)


@njit
def _upper_tail(x):
    """1 - Phi(x)."""
    return 0.5 * math.erfc(x * _INV_SQRT2)


@njit
def _ndtr(x):
    """Phi(x), the standard normal cdf (as ``scipy.special.ndtr``, to a few ulp)."""
    return 0.5 * math.erfc(-x * _INV_SQRT2)


@njit
def _ndtri(p):
    """Phi^-1(p): Acklam's rational approximation (relative error below 1.2e-9) and one Halley step on Phi
    (cubic convergence: to rounding level); the lower tail is solved and mirrored, so 1 - p stays exact."""
    if p <= 0.0:
        return -math.inf
    if p >= 1.0:
        return math.inf
    q = p if p < 0.5 else 1.0 - p
    if q < 0.02425:
        t = math.sqrt(-2.0 * math.log(q))
        z = (((((_NI_C[0] * t + _NI_C[1]) * t + _NI_C[2]) * t + _NI_C[3]) * t + _NI_C[4]) * t + _NI_C[5]) / (
            (((_NI_D[0] * t + _NI_D[1]) * t + _NI_D[2]) * t + _NI_D[3]) * t + 1.0
        )
    else:
        r = q - 0.5
        s = r * r
        z = (
            (((((_NI_A[0] * s + _NI_A[1]) * s + _NI_A[2]) * s + _NI_A[3]) * s + _NI_A[4]) * s + _NI_A[5])
            * r
            / (((((_NI_B[0] * s + _NI_B[1]) * s + _NI_B[2]) * s + _NI_B[3]) * s + _NI_B[4]) * s + 1.0)
        )
    e = _ndtr(z) - q
    u = e / (_INV_SQRT_2PI * math.exp(-0.5 * z * z))
    z = z - u / (1.0 + 0.5 * z * u)
    return z if p < 0.5 else -z


@njit
def _owens_t_core(h, a, ah, e_h, e_ah, herf_ah):
    """T(h, a) for h > 0, 0 <= a <= 1, ``ah = a h``, given ``e_h = exp(-h^2 / 2)``, ``e_ah = exp(-ah^2 / 2)``
    and ``herf_ah = Phi(ah) - 1/2`` (shared with the other end of an edge): the method of Patefield and
    Tandy's table for (h, a). Each series keeps one multiply-add per step on its loop-carried dependency."""
    if a == 0.0:
        return 0.0
    if a == 1.0:
        return 0.5 * (0.5 + herf_ah) * (0.5 - herf_ah)
    if h > 9.0:  # T(h, a) <= atan(a) exp(-h^2 / 2) / (2 pi) < 3.3e-19
        return 0.0
    ih = 0  # the table's interval of h and of a: how many of the (ascending) edges are below, without branches
    for i in range(14):
        ih += h > _OT_H_EDGES[i]
    ia = 0
    for i in range(7):
        ia += a > _OT_A_EDGES[i]
    cell = _OT_CELL[ia, ih]
    method = _OT_METHOD[cell]
    m = _OT_ORDER[cell]
    hh = h * h
    if method == 1:  # T1: Owen's series in a, exp(-h^2/2) expanded (small h or small a)
        hs = -0.5 * hh
        aa = a * a
        aj = a * _INV_2PI
        dj = math.expm1(hs)
        gj = hs * e_h
        val = math.atan(a) * _INV_2PI
        j = 1
        while True:
            val += dj * aj * _OT_INV[2 * j - 1]
            if m <= j:
                break
            j += 1
            aj *= aa
            dj = gj - dj
            gj *= hs * _OT_INV[j]
        return val
    if method == 2 or method == 3:
        # T2: 1 / (1 + x^2) as its power series, T3: as a Chebyshev polynomial, integrated term by term against
        # exp(-h^2 x^2 / 2) on [0, a]: the moments z_i of x^(2i) by z_(i+1) = (2i + 1) y z_i - yv_i (T2 with the
        # alternating sign folded in). The moments fall with i (x <= a <= 1): T2 stops once a^(2k + 2) z0 bounds
        # what is left below _OT_TOL (over the prefactor e), T3 once (terms left) z_i (|c_i| <= 1) does.
        e = e_h * _INV_SQRT_2PI
        tol = _OT_TOL / e
        aa = a * a
        y = 1.0 / hh
        yv = y * a * e_ah * _INV_SQRT_2PI
        z = herf_ah / h
        if method == 2:
            maxi = 2 * m + 1
            rest = z * aa
            val = 0.0
            i = 1
            while True:
                val += z
                if maxi <= i or rest < tol:
                    break
                z = yv - (i * y) * z
                yv *= -aa
                i += 2
                rest *= aa
            return val * e
        n = _OT_T3_COEF.shape[0]
        even = 0.0
        odd = 0.0
        i = 0
        while True:  # two steps at a time: the dependency is one multiply-subtract per two terms
            even += z * _OT_T3_COEF[i]
            if i + 1 >= n:
                break
            c0 = (2 * i + 1) * y
            c1 = (2 * i + 3) * y
            yv1 = yv * aa
            odd += (c0 * z - yv) * _OT_T3_COEF[i + 1]
            z = (c1 * c0) * z - (c1 * yv + yv1)
            yv = yv1 * aa
            i += 2
            if i >= n or abs(z) * (n - i) < tol:
                break
        return (even + odd) * e
    if method == 4:  # T4: series in a with exp(-h^2 (1 + a^2) / 2) factored out, two steps at a time
        maxi = 2 * m + 1
        naa = -a * a
        naa2 = naa * naa
        ai = a * e_h * e_ah * _INV_2PI
        yi = 1.0
        val = ai
        i = 1
        while i + 4 <= maxi:
            inv1 = _OT_INV[i + 2]
            inv2 = _OT_INV[i + 4]
            c1 = hh * inv1
            c2 = hh * inv2
            y1 = inv1 - c1 * yi
            yi = (inv2 - c2 * inv1) + (c2 * c1) * yi
            a1 = ai * naa
            ai = ai * naa2
            val += a1 * y1 + ai * yi
            i += 4
        if i + 2 <= maxi:
            inv1 = _OT_INV[i + 2]
            val += ai * naa * (inv1 - (hh * inv1) * yi)
        return val
    if method == 5:  # T5: Gauss-Legendre quadrature of the defining integral
        aa = a * a
        nhh = -0.5 * hh
        val = 0.0
        for i in range(_OT_T5_X2.shape[0]):
            r = 1.0 + aa * _OT_T5_X2[i]
            val += _OT_T5_W[i] * math.exp(nhh * r) / r
        return val * a
    # T6: a close to 1
    normh = _upper_tail(h)
    y = 1.0 - a
    r = math.atan2(y, 1.0 + a)
    val = 0.5 * normh * (1.0 - normh)
    if r != 0.0:
        val -= r * math.exp(-y * hh / (2.0 * r)) * _INV_2PI
    return val


@njit
def _erf_pair(x):
    """(Phi(x) - 1/2, 1 - Phi(x)) for x >= 0 from one special function call, the one accurate there (the other
    by a subtraction that loses nothing: the two differ by at least 1/4 where it is taken)."""
    if x > 0.67:
        tail = _upper_tail(x)
        return 0.5 - tail, tail
    herf = _half_erf(x)
    return herf, 0.5 - herf


@njit
def _owens_t_end(h, t, e_h, herf_h, tail_h):
    """T(h, t / h) for h > 0: an end of an edge at signed position t along it, h the mean's distance from its
    line, with ``e_h``, ``herf_h``, ``tail_h`` = exp(-h^2 / 2), Phi(h) - 1/2, 1 - Phi(h). For |t| > h, from
    T(|t|, h / |t|) (Owen 1956, eq. 2.3), as Patefield and Tandy do for a > 1."""
    at = abs(t)
    if at == 0.0:
        return 0.0
    if at > h and at > 9.0:  # as below with 1 - Phi(|t|) < 1.2e-19 and T(|t|, h / |t|) < 3.3e-19 left out
        val = 0.5 * tail_h
    else:
        e_t = math.exp(-0.5 * at * at)
        herf_t, tail_t = _erf_pair(at)
        if at <= h:
            val = _owens_t_core(h, at / h, at, e_h, e_t, herf_t)
        elif at <= 0.67:
            val = 0.25 - herf_h * herf_t - _owens_t_core(at, h / at, h, e_t, e_h, herf_h)
        else:
            val = 0.5 * (tail_h + tail_t) - tail_h * tail_t - _owens_t_core(at, h / at, h, e_t, e_h, herf_h)
    return -val if t < 0.0 else val


@njit
def _owens_t(h, a):
    """Owen's T function T(h, a), as ``scipy.special.owens_t`` (the same algorithm) within 1e-16 or so."""
    h = abs(h)
    if h == math.inf or a == 0.0:
        return 0.0
    if h == 0.0:
        return math.atan(a) * _INV_2PI
    if abs(a) == math.inf:
        return math.copysign(0.5 * _upper_tail(h), a)
    herf_h, tail_h = _erf_pair(h)
    return _owens_t_end(h, a * h, math.exp(-0.5 * h * h), herf_h, tail_h)


@njit
def _octagon_into(phi, le, we, lo, wo, vx, vy):
    """:func:`_octagon` of one relative heading, written into vx, vy (8,)."""
    k = math.floor(phi / _HALF_PI)
    p = phi - k * _HALF_PI
    if k - 2.0 * math.floor(0.5 * k) == 1.0:
        lo, wo = wo, lo
    cp, sp = math.cos(p), math.sin(p)
    e0x, e1x, e3x = le, lo * cp, -wo * sp
    e1y, e2y, e3y = lo * sp, we, wo * cp
    # vertex k: (sum of the edges before k) - (half of e0 + e1 + e2 + e3), as _VERTEX_COEF
    x0 = -0.5 * (e0x + e1x + e3x)
    y0 = -0.5 * (e1y + e2y + e3y)
    vx[0], vy[0] = x0, y0
    vx[1], vy[1] = x0 + e0x, y0
    vx[2], vy[2] = x0 + e0x + e1x, y0 + e1y
    vx[3], vy[3] = x0 + e0x + e1x, y0 + e1y + e2y
    vx[4], vy[4] = x0 + e0x + e1x + e3x, y0 + e1y + e2y + e3y
    vx[5], vy[5] = x0 + e1x + e3x, y0 + e1y + e2y + e3y
    vx[6], vy[6] = x0 + e3x, y0 + e2y + e3y
    vx[7], vy[7] = x0 + e3x, y0 + e3y


@njit
def _octagon_mass(vx, vy, mx, my, cxx, cxy, cyy, h_range, wx, wy):
    """:func:`_whitened_mass` of one octagon (vx, vy (8,); wx, wy scratch (8,)), edges pruned as there, and also
    an edge whose every point is min(``h_range``, ``_OWENS_T_RANGE``) whitened sd or more from the mean (its term
    is the Gaussian mass beyond it within an angle below pi: < exp(-8.7^2 / 2) / 2 = 1.8e-17 at 8.7) or of zero
    length (term 0)."""
    l11 = math.sqrt(cxx + _JITTER_M2)
    l21 = cxy / l11
    l22 = math.sqrt(max(cyy + _JITTER_M2 - l21 * l21, _JITTER_M2))
    r11 = 1.0 / l11
    r22 = 1.0 / l22
    for k in range(8):
        x = (vx[k] - mx) * r11
        wx[k] = x
        wy[k] = (vy[k] - my - l21 * x) * r22
    far2 = min(h_range, _OWENS_T_RANGE) ** 2
    h_range2 = h_range * h_range
    inside = 1.0
    corr = 0.0
    for k in range(8):
        n = k + 1 if k < 7 else 0
        dx = wx[n] - wx[k]
        dy = wy[n] - wy[k]
        cross = dy * wx[k] - dx * wy[k]  # h times the length: its sign says on which side the mean is
        if not cross >= 0.0:  # (a NaN from an invalid covariance counts as outside, as in the reference)
            inside = 0.0
        len2 = dx * dx + dy * dy
        if len2 == 0.0 or not cross * cross < h_range2 * len2:  # |h| < h_range, before a square root
            continue
        length = math.sqrt(len2)
        inv = 1.0 / (length + 1e-300)
        h = cross * inv
        t1 = (dx * wx[k] + dy * wy[k]) * inv
        t2 = t1 + length
        d2 = h * h
        if t1 > 0.0:
            d2 += t1 * t1
        elif t2 < 0.0:
            d2 += t2 * t2
        if d2 >= far2:
            continue
        ah = max(abs(h), 1e-12)
        e_h = math.exp(-0.5 * ah * ah)
        herf_h, tail_h = _erf_pair(ah)
        corr += math.copysign(1.0, h) * (
            _owens_t_end(ah, t2, e_h, herf_h, tail_h) - _owens_t_end(ah, t1, e_h, herf_h, tail_h)
        )
    return inside - corr


@njit
def _batch_kernel(ep, es, m, c, osz, gl_x, gl_w, span, width_per_scale, min_width, h_range, far_sd, zero_sd, out):
    """:func:`collision_probability_batch` on flat float64 arrays ep (B, 3), es (B, 2), m (B, 3), c (B, 9), osz
    (B, 2), into out (B,): per element, :func:`_element` (pieces, nodes and their order as in ``_integrate``)."""
    work = _work(gl_x.shape[0])
    for b in range(ep.shape[0]):
        eh = ep[b, 2]
        out[b] = _element(
            ep[b, 0], ep[b, 1], eh, math.cos(eh), math.sin(eh), es[b, 0], es[b, 1], osz[b, 0], osz[b, 1],
            m[b], c[b], gl_x, gl_w, span, width_per_scale, min_width, h_range, far_sd, zero_sd, work,
        )  # fmt: skip


@njit
def _mixture_kernel(ep, le, we, m, c, lo, wo, gl_x, gl_w, span, width_per_scale, min_width, h_range, far_sd, zero_sd,
                    steps, out):  # fmt: skip
    """The collision probability of one obstacle's mixture at the ego's poses (:func:`mixture_probabilities`):
    ep (H, 3), m (J, H, 3), c (J, H, 9), at the steps ``h`` where ``steps[h]``, into out (J, H) (the other
    steps are left as they are); each element by :func:`_element`, as :func:`_batch_kernel` computes it
    (the same bits), the ego pose's cosine and sine once per step."""
    work = _work(gl_x.shape[0])
    for h in range(ep.shape[0]):
        if not steps[h]:
            continue
        ex, ey, eh = ep[h, 0], ep[h, 1], ep[h, 2]
        ch, sh = math.cos(eh), math.sin(eh)
        for j in range(m.shape[0]):
            out[j, h] = _element(
                ex, ey, eh, ch, sh, le, we, lo, wo, m[j, h], c[j, h], gl_x, gl_w, span, width_per_scale, min_width,
                h_range, far_sd, zero_sd, work,
            )  # fmt: skip


@njit
def _mixture_bound_kernel(ep, le, we, m, c, lo, wo, span, h_range, far_sd, zero_sd, out):
    """An upper bound on each element of :func:`_mixture_kernel` (the same arguments), into out (J, H): 0
    where the element is exactly 0 (the far cut; :func:`_whitened_gap` beyond ``zero_sd``), else
    ``Phi(-gap)`` with room for the integral's rounding (its nodes' weights sum to 1, each node's mass is at
    most ``Phi(-gap)`` plus the skipped edges' < 1.8e-17 each and rounding), 1 without a gap."""
    for h in range(ep.shape[0]):
        ex, ey, eh = ep[h, 0], ep[h, 1], ep[h, 2]
        ch, sh = math.cos(eh), math.sin(eh)
        for j in range(m.shape[0]):
            far, mx, my, kx, ky, cxx, cxy, cyy, sd, mu, reach = _frame(
                ex, ey, eh, ch, sh, le, we, lo, wo, m[j, h], c[j, h], far_sd
            )
            if far:
                out[j, h] = 0.0
                continue
            reach_off = 0.0 if sd < _MIN_HEADING_SD else span * sd
            gap = _whitened_gap(mx, my, kx, ky, cxx, cxy, cyy, reach_off, le, we, lo, wo, reach)
            if _zero_tests_hold(h_range, zero_sd) and gap > zero_sd:
                out[j, h] = 0.0
            elif gap > 0.0:
                out[j, h] = min(1.0, _ndtr(-gap) * (1.0 + 1e-9) + 1e-14)
            else:
                out[j, h] = 1.0


@njit
def _work(n_gl):
    """Scratch of :func:`_element` (octagons, the kink list) and its cache of heading pieces: the last four
    pieces' ``(za, zb)``, weight and the inverse-Phi of their nodes, with ``counts[0]`` pieces used and
    ``counts[1]`` the next slot (a piece's weight and nodes depend on ``(za, zb)`` alone, and elements
    repeat pieces)."""
    return (
        np.empty(8), np.empty(8), np.empty(8), np.empty(8), np.empty(64),
        np.empty((4, 2)), np.empty(4), np.empty((4, n_gl)), np.zeros(2, dtype=np.int64),
    )  # fmt: skip


@njit_inline
def _frame(ex, ey, eh, ch, sh, le, we, lo, wo, mb, cb, far_sd):
    """:func:`_ego_frame`, the far cut and :func:`_condition`'s gain and conditional covariance of one
    element (``ch, sh``: the cosine and sine of the ego's heading ``eh``): ``(far, mx, my, kx, ky, cxx, cxy,
    cyy, sd, mu, reach)``."""
    dx, dy = mb[0] - ex, mb[1] - ey
    sxx, sxy, sxh, syy, syh, var_h = cb[0], cb[1], cb[2], cb[4], cb[5], cb[8]
    mx, my = ch * dx + sh * dy, -sh * dx + ch * dy
    rxx = ch * ch * sxx + 2 * ch * sh * sxy + sh * sh * syy
    ryy = sh * sh * sxx - 2 * ch * sh * sxy + ch * ch * syy
    rxy = (ch * ch - sh * sh) * sxy + ch * sh * (syy - sxx)
    gx, gy = ch * sxh + sh * syh, -sh * sxh + ch * syh
    mu = mb[2] - eh
    reach = 0.5 * (math.hypot(le, we) + math.hypot(lo, wo))
    tr, det = rxx + ryy, rxx * ryy - rxy * rxy
    sd_max = math.sqrt(max(0.5 * tr + math.sqrt(max(0.25 * tr * tr - det, 0.0)), _JITTER_M2))
    if not math.hypot(mx, my) - reach <= far_sd * sd_max:
        return True, mx, my, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, mu, reach
    if var_h > 0:
        kx, ky = gx / var_h, gy / var_h
    else:
        kx, ky = 0.0, 0.0
    cxx, cxy, cyy = rxx - kx * gx, rxy - kx * gy, ryy - ky * gy
    sd = math.sqrt(max(var_h, 0.0))
    return False, mx, my, kx, ky, cxx, cxy, cyy, sd, mu, reach


@njit_inline
def _zero_tests_hold(h_range, zero_sd):
    """Whether a whitened gap beyond ``zero_sd`` makes an integral exactly 0: every edge's Owen's T terms
    are skipped before it (``zero_sd = inf`` turns the tests off)."""
    return min(h_range, _OWENS_T_RANGE) * (1.0 + 1e-6) < zero_sd


@njit_inline
def _whitened_gap(mx, my, kx, ky, cxx, cxy, cyy, reach_off, le, we, lo, wo, reach):
    """A lower bound on the whitened distance (in the metric :func:`_octagon_mass` whitens with) from every
    node's conditional mean ``(mx + kx d, my + ky d)``, ``|d| < reach_off``, to every heading's octagon
    (negative or NaN: none). Every octagon lies in the box ``|x| <= le / 2 + r``, ``|y| <= we / 2 + r``
    (``r`` the obstacle's half diagonal) and in the disc of radius ``reach``; a direction ``u`` bounds the
    distance from below by ``(u . m - support(u)) / sqrt(u' S u)`` (Cauchy-Schwarz, ``S`` the whitening's
    covariance), taken for the box's axes and the mean's direction, each at its least over the nodes'
    range of ``d``. So each node's mass is at most ``Phi(-gap)`` (the half-plane beyond the nearest point),
    and beyond ``_OWENS_T_RANGE`` (with room for rounding) exactly 0: the mean is outside and every edge is
    skipped."""
    l11 = math.sqrt(cxx + _JITTER_M2)
    l21 = cxy / l11
    l22 = math.sqrt(max(cyy + _JITTER_M2 - l21 * l21, _JITTER_M2))
    s_xx, s_xy, s_yy = l11 * l11, l11 * l21, l21 * l21 + l22 * l22  # L L^T
    r_o = 0.5 * math.hypot(lo, wo)
    ax, ay = 0.5 * le + r_o, 0.5 * we + r_o
    gap = (max(0.0, abs(mx) - abs(kx) * reach_off) - ax) / math.sqrt(s_xx)
    gap = max(gap, (max(0.0, abs(my) - abs(ky) * reach_off) - ay) / math.sqrt(s_yy))
    r0 = math.hypot(mx, my)
    if r0 > 0.0:
        ux, uy = mx / r0, my / r0
        s_u = math.sqrt(max(ux * ux * s_xx + 2.0 * ux * uy * s_xy + uy * uy * s_yy, 1e-300))
        support = min(reach, abs(ux) * ax + abs(uy) * ay)
        gap = max(gap, (r0 - abs(ux * kx + uy * ky) * reach_off - support) / s_u)
    return gap


@njit
def _element(ex, ey, eh, ch, sh, le, we, lo, wo, mb, cb, gl_x, gl_w, span, width_per_scale, min_width, h_range,
             far_sd, zero_sd, work):  # fmt: skip
    """One element of :func:`collision_probability_batch`: the ego at ``(ex, ey, eh)`` (``ch, sh``: the
    cosine and sine of ``eh``), sizes ``(le, we)`` and ``(lo, wo)``, the obstacle's mean ``mb`` (3,) and
    covariance ``cb`` (9,); ``work``: :func:`_work`. :func:`_frame` (the far cut), the exact-zero test
    (:func:`_whitened_gap` beyond ``zero_sd``; ``inf`` turns it off) and :func:`_integrate` (pieces, nodes
    and their order as there)."""
    vx, vy, wx, wy, hard, cache_z, cache_du, cache_node, counts = work
    far, mx, my, kx, ky, cxx, cxy, cyy, sd, mu, reach = _frame(ex, ey, eh, ch, sh, le, we, lo, wo, mb, cb, far_sd)
    if far:
        return 0.0
    exact = sd < _MIN_HEADING_SD
    piece_test = _zero_tests_hold(h_range, zero_sd)
    if piece_test:
        reach_off = 0.0 if exact else span * sd
        if _whitened_gap(mx, my, kx, ky, cxx, cxy, cyy, reach_off, le, we, lo, wo, reach) > zero_sd:
            return 0.0
    n_gl = gl_x.shape[0]
    norm = _ndtr(span) - _ndtr(-span)
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    sd_min = math.sqrt(max(0.5 * tr - math.sqrt(max(0.25 * tr * tr - det, 0.0)), _JITTER_M2))
    motion = sd * (math.hypot(kx, ky) + 0.5 * math.hypot(lo, wo))
    scale = sd_min / max(motion, 1e-300)
    # the heading integral: hard breakpoints (ends and kinks), equal pieces, Gauss-Legendre nodes in Phi(z)
    sd1 = 1.0 if exact else sd
    width = 2 * span if exact else min(max(width_per_scale * scale, min_width), 2 * span)
    j_lo = math.ceil((mu - span * sd1) / _HALF_PI)
    j_hi = math.floor((mu + span * sd1) / _HALF_PI)
    n_kink = 0 if exact else max(int(j_hi - j_lo + 1), 0)
    if n_kink + 2 > hard.shape[0]:
        hard = np.empty(2 * (n_kink + 2))
    hard[0] = -span
    for i in range(n_kink):
        hard[i + 1] = min(max(((j_lo + i) * _HALF_PI - mu) / sd1, -span), span)
    hard[n_kink + 1] = span
    total = 0.0
    for s in range(n_kink + 1):
        sa, sb = hard[s], hard[s + 1]
        pieces = int(math.ceil((sb - sa) / width))
        if pieces <= 0:
            continue
        step = (sb - sa) / pieces
        for i in range(pieces):
            za, zb = sa + i * step, sa + (i + 1) * step
            if not zb > za:
                continue
            # a piece's weight and nodes depend on (za, zb) alone, and elements repeat pieces (no kink in
            # range: [-span, span]; a kink at the mean: [-span, 0], [0, span]): looked up, else computed
            slot = -1
            for q in range(counts[0]):
                if cache_z[q, 0] == za and cache_z[q, 1] == zb:
                    slot = q
                    break
            if slot < 0:
                slot = counts[1]
                counts[1] = (slot + 1) % cache_z.shape[0]
                counts[0] = max(counts[0], slot + 1)
                ua, ub = _ndtr(za), _ndtr(zb)
                cache_z[slot, 0], cache_z[slot, 1] = za, zb
                cache_du[slot] = (ub - ua) / norm
                for g in range(n_gl):
                    cache_node[slot, g] = _ndtri(ua + (ub - ua) * (0.5 * (gl_x[g] + 1.0)))
            du = cache_du[slot]
            if piece_test and not exact:  # a piece whose nodes' means are all beyond every octagon adds exactly 0
                d_mid, d_half = 0.5 * sd1 * (za + zb), 0.5 * sd1 * (zb - za)
                mx_p, my_p = mx + kx * d_mid, my + ky * d_mid
                if _whitened_gap(mx_p, my_p, kx, ky, cxx, cxy, cyy, d_half, le, we, lo, wo, reach) > zero_sd:
                    continue
            if exact:  # every node at the mean heading: one octagon
                _octagon_into(mu, le, we, lo, wo, vx, vy)
                mass = _octagon_mass(vx, vy, mx, my, cxx, cxy, cyy, h_range, wx, wy)
                for g in range(n_gl):
                    total += du * (0.5 * gl_w[g]) * mass
                continue
            for g in range(n_gl):
                off = sd1 * cache_node[slot, g]
                _octagon_into(mu + off, le, we, lo, wo, vx, vy)
                mass = _octagon_mass(vx, vy, mx + kx * off, my + ky * off, cxx, cxy, cyy, h_range, wx, wy)
                total += du * (0.5 * gl_w[g]) * mass
    return min(max(total, 0.0), 1.0)


@njit
def _licom_mode_kernel(px, py, ph, mx_w, my_w, mh, sxx, sxy, syy, sxh, syh, var_h, le, we, lo, wo, span, h_range,
                       gl_x, gl_w, out):  # fmt: skip
    """One mode's collision probability at ego poses (px, py, ph) (K,) by the LICOM fast path's three-node
    heading rule (``lavqa_sumo.risk.licom._mode_probability_fast``, same order of operations), into out (K,);
    the obstacle's pose mean (mx_w, my_w, mh) and covariance entries in world coordinates. What depends on a
    pose's heading alone (the nodes, weights, the rotated and conditioned covariance) is kept for the last
    eight headings: a map's poses share a few lane headings."""
    vx = np.empty(8)
    vy = np.empty(8)
    wx = np.empty(8)
    wy = np.empty(8)
    n_slots = 8
    key = np.empty(n_slots)
    n_used = 0
    next_slot = 0
    ws = np.empty((n_slots, 3))
    offs = np.empty((n_slots, 3))
    nn = np.empty(n_slots, dtype=np.int64)
    frame = np.empty((n_slots, 7))  # cos, sin, kx, ky, cxx, cxy, cyy
    sdh = math.sqrt(max(var_h, 0.0))
    ua, ub = _ndtr(-span), _ndtr(span)
    for k in range(px.shape[0]):
        eh = ph[k]
        mu = mh - eh
        slot = -1
        for q in range(n_used):
            if key[q] == eh:
                slot = q
                break
        if slot < 0:
            slot = next_slot
            next_slot = (next_slot + 1) % n_slots
            n_used = max(n_used, slot + 1)
            key[slot] = eh
            if sdh > 1e-7:
                kink = np.rint(mu / _HALF_PI) * _HALF_PI
                zk = min(max((kink - mu) / sdh, -span), span)
                um = _ndtr(zk)
                if (um - ua) >= (ub - um):  # the larger piece gets two Gauss-Legendre nodes, the smaller its midpoint
                    big_lo, big_hi, small_lo, small_hi = ua, um, um, ub
                else:
                    big_lo, big_hi, small_lo, small_hi = um, ub, ua, um
                for g in range(2):
                    offs[slot, g] = sdh * _ndtri(big_lo + (big_hi - big_lo) * 0.5 * (gl_x[g] + 1.0))
                    ws[slot, g] = (big_hi - big_lo) * 0.5 * gl_w[g] / (ub - ua)
                offs[slot, 2] = sdh * _ndtri(0.5 * (small_lo + small_hi))
                ws[slot, 2] = (small_hi - small_lo) / (ub - ua)
                nn[slot] = 3
            else:
                offs[slot, 0] = 0.0
                ws[slot, 0] = 1.0
                nn[slot] = 1
            # the obstacle's covariance in the pose's ego frame, its position conditioned on the heading
            ch, sh = math.cos(eh), math.sin(eh)
            rxx = ch * ch * sxx + 2 * ch * sh * sxy + sh * sh * syy
            ryy = sh * sh * sxx - 2 * ch * sh * sxy + ch * ch * syy
            rxy = (ch * ch - sh * sh) * sxy + ch * sh * (syy - sxx)
            gx, gy = ch * sxh + sh * syh, -sh * sxh + ch * syh
            if var_h > 0:
                kx, ky = gx / var_h, gy / var_h
            else:
                kx, ky = 0.0, 0.0
            frame[slot, 0], frame[slot, 1], frame[slot, 2], frame[slot, 3] = ch, sh, kx, ky
            frame[slot, 4], frame[slot, 5], frame[slot, 6] = rxx - kx * gx, rxy - kx * gy, ryy - ky * gy
        ch, sh, kx, ky = frame[slot, 0], frame[slot, 1], frame[slot, 2], frame[slot, 3]
        cxx, cxy, cyy = frame[slot, 4], frame[slot, 5], frame[slot, 6]
        dx, dy = mx_w - px[k], my_w - py[k]
        mx, my = ch * dx + sh * dy, -sh * dx + ch * dy
        total = 0.0
        for n in range(nn[slot]):
            w = ws[slot, n]
            if not w > 0.0:
                continue
            off = offs[slot, n]
            _octagon_into(mu + off, le, we, lo, wo, vx, vy)
            total += w * _octagon_mass(vx, vy, mx + kx * off, my + ky * off, cxx, cxy, cyy, h_range, wx, wy)
        out[k] = min(max(total, 0.0), 1.0)

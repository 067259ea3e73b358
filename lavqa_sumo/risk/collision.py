"""Collision probability of an exactly known ego rectangle and a Gaussian obstacle rectangle (pure numpy).

The paper's Definition "Collision Probability", ``P(E ∩ O ≠ ∅)`` for one Gaussian pose, exact up to a
heading quadrature: the Minkowski octagon, the whitened Gaussian's mass on it by Owen's T, the heading
integral split at the kinks (``docs/risk.md``, "Collision probability").
:func:`collision_probability_batch` broadcasts over leading dimensions (horizon steps, modes, map
poses); :func:`collision_probability` is one element of it; :func:`combine_obstacles` combines
obstacles.
"""

from __future__ import annotations

import numpy as np
from scipy.special import ndtr, ndtri, owens_t

__all__ = [
    "collision_probability",
    "collision_probability_batch",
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
    is where "far" begins (a smaller one trades accuracy, ``T < exp(-h_range^2 / 2) / 4``, for speed).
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
        rows, cols = np.nonzero(np.abs(h) < h_range)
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
    ego_pose = np.asarray(ego_pose, dtype=float)
    ego_size = np.asarray(ego_size, dtype=float)
    mean = np.asarray(obstacle_mean, dtype=float)
    cov = np.asarray(obstacle_cov, dtype=float)
    obstacle_size = np.asarray(obstacle_size, dtype=float)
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

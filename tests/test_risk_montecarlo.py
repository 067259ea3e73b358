"""Independent, seeded Monte Carlo reference for ``lavqa_sumo.risk.collision_probability``.

Nothing here comes from ``lavqa_sumo`` except the two functions under test (imported lazily,
so the reference's own sanity tests run even if the module is missing). The reference draws
N obstacle poses (x, y, heading) from the full 3-D Gaussian with ``numpy.random.default_rng``
and a fixed seed per case and tests overlap with the separating-axis theorem on the 4 edge normals
(``montecarlo.boxes_overlap``, on the centres' offset and relative heading; the cases are placed with
a second form of it on the rectangles' corners). Both SAT tests are checked against shapely and the
whole estimator against a closed form (axis-aligned, position-only uncertainty).

Requirement checked: |p - p_mc| <= 0.005 absolute, for position sd up to 3 m, |rho| up to 0.9
(x-y and position-heading), heading sd up to 0.3 rad, car (3.5 x 1.6) to bus (12 x 2.55),
near / touching / overlapping-mean / far cases and all relative headings (exact and near
multiples of pi/2, arbitrary), with arbitrary ego headings. With N = 1_000_000 the MC standard
error is at most 0.5 / sqrt(N) = 0.0005, so MC noise uses well under half the tolerance.
"""

from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass

import numpy as np
import pytest
import shapely
from conftest import shared_once
from montecarlo import boxes_overlap, split_by_distance

TOL = 0.005
N_MC = 1_000_000
CHUNK = 50_000
PI = math.pi

CAR = (3.5, 1.6)
SEDAN = (4.6, 1.8)
VAN = (5.5, 2.0)
TRUCK = (8.5, 2.5)
BUS = (12.0, 2.55)
NAMED_SIZES = {"car": CAR, "sedan": SEDAN, "van": VAN, "truck": TRUCK, "bus": BUS}


def _risk():
    """The functions under test (the only import from lavqa_sumo)."""
    from lavqa_sumo.risk.collision import collision_probability, collision_probability_batch

    return collision_probability, collision_probability_batch


# --------------------------------------------------------------------------------------------
# Independent geometry: corners + separating-axis theorem
# --------------------------------------------------------------------------------------------


_SL = (1.0, -1.0, -1.0, 1.0)  # corner signs along the heading (front-left, rear-left, ...)
_SW = (1.0, 1.0, -1.0, -1.0)  # corner signs across the heading


def rect_corners(pose, size):
    """Corners of centre-pose rectangles as two lists (xs, ys) of 4 broadcast arrays each,
    counter-clockwise: front-left, rear-left, rear-right, front-right. Broadcasts over
    leading dimensions of pose (..., 3) and size (..., 2). Kept as separate 1-D columns
    because that is ~5x faster in numpy than reductions over a length-4 axis."""
    pose = np.asarray(pose, dtype=float)
    size = np.asarray(size, dtype=float)
    x, y, h = pose[..., 0], pose[..., 1], pose[..., 2]
    c, s = np.cos(h), np.sin(h)
    lx, ly = 0.5 * size[..., 0] * c, 0.5 * size[..., 0] * s  # half-length along the heading
    wx, wy = -0.5 * size[..., 1] * s, 0.5 * size[..., 1] * c  # half-width to the left
    xs = [x + a * lx + b * wx for a, b in zip(_SL, _SW)]
    ys = [y + a * ly + b * wy for a, b in zip(_SL, _SW)]
    return xs, ys


def corners_array(corners):
    """(..., 4, 2) array from rect_corners' output."""
    xs, ys = corners
    return np.stack([np.stack(np.broadcast_arrays(*xs), -1), np.stack(np.broadcast_arrays(*ys), -1)], -1)


def _max4(v):
    return np.maximum(np.maximum(v[0], v[1]), np.maximum(v[2], v[3]))


def _min4(v):
    return np.minimum(np.minimum(v[0], v[1]), np.minimum(v[2], v[3]))


def sat_overlap(a, b):
    """True where the rectangles with corners a, b (rect_corners output) overlap; touching
    counts. Separating-axis theorem: the candidate axes are the normals of two adjacent edges
    of each rectangle (the other two edges are parallel to these); no normalisation needed."""
    overlap = None
    for xs, ys in (a, b):
        for i in (0, 1):
            nx, ny = ys[i] - ys[i + 1], xs[i + 1] - xs[i]  # normal of edge i -> i+1
            pa = [nx * x + ny * y for x, y in zip(*a)]
            pb = [nx * x + ny * y for x, y in zip(*b)]
            ok = (_max4(pa) >= _min4(pb)) & (_max4(pb) >= _min4(pa))
            overlap = ok if overlap is None else overlap & ok
    return overlap


def sample_gaussian(rng, mean, cov, n):
    """n draws from N(mean, cov) via a symmetric square root (tolerates near-singular cov)."""
    w, v = np.linalg.eigh(np.asarray(cov, dtype=float))
    root = v * np.sqrt(np.clip(w, 0.0, None))
    z = rng.standard_normal((n, len(mean)))
    return np.asarray(mean, dtype=float) + z @ root.T


def mc_collision_probability(ego_pose, ego_size, mean, cov, obstacle_size, seed, n=N_MC):
    """Fraction of obstacle poses drawn from N(mean, cov) whose rectangle overlaps the ego's.

    Only the draws the centres' distance leaves undecided (:func:`montecarlo.split_by_distance`) go
    through the separating-axis test (:func:`montecarlo.boxes_overlap`); the count is the one the test of
    every draw gives."""
    rng = np.random.default_rng(seed)
    ex, ey = float(ego_pose[0]), float(ego_pose[1])
    hits = 0
    done = 0
    while done < n:
        m = min(CHUNK, n - done)
        poses = sample_gaussian(rng, mean, cov, m)
        sure, undecided = split_by_distance((poses[:, 0] - ex) ** 2 + (poses[:, 1] - ey) ** 2, ego_size, obstacle_size)
        hits += int(sure.sum()) + int(boxes_overlap(ego_pose, ego_size, poses[undecided], obstacle_size).sum())
        done += m
    return hits / n


def make_cov(sx, sy, sh, rxy=0.0, rxh=0.0, ryh=0.0):
    corr = np.array([[1.0, rxy, rxh], [rxy, 1.0, ryh], [rxh, ryh, 1.0]])
    assert np.linalg.eigvalsh(corr).min() > 0.0, "correlation matrix must be positive definite"
    sd = np.array([sx, sy, sh])
    return corr * np.outer(sd, sd)


def touch_distance(ego_pose, ego_size, obstacle_heading, obstacle_size, alpha):
    """Centre distance along ego-frame direction alpha at which the two rectangles just touch.

    The Minkowski difference of two convex sets is convex and contains the origin, so along a
    ray overlap holds on [0, t*] and the boundary is found by bisection.
    """
    ex, ey, eh = ego_pose
    d = np.array([math.cos(eh + alpha), math.sin(eh + alpha)])
    ego_c = rect_corners(ego_pose, ego_size)

    def hit(t):
        pose = (ex + t * d[0], ey + t * d[1], obstacle_heading)
        return bool(sat_overlap(ego_c, rect_corners(pose, obstacle_size)))

    lo, hi = 0.0, 0.5 * (math.hypot(*ego_size) + math.hypot(*obstacle_size)) + 1e-9
    assert hit(lo) and not hit(hi * 1.0001)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if hit(mid) else (lo, mid)
    return 0.5 * (lo + hi)


def place(ego_pose, ego_size, obstacle_heading, obstacle_size, alpha, gap):
    """Obstacle centre (x, y) at touching distance + gap along ego-frame direction alpha."""
    t = touch_distance(ego_pose, ego_size, obstacle_heading, obstacle_size, alpha) + gap
    ex, ey, eh = ego_pose
    return ex + t * math.cos(eh + alpha), ey + t * math.sin(eh + alpha)


# --------------------------------------------------------------------------------------------
# Cases
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    name: str
    ego_pose: tuple
    ego_size: tuple
    mean: tuple
    cov: tuple  # 3x3 as nested tuples (hashable)
    obstacle_size: tuple
    seed: int

    def args(self):
        return (
            np.array(self.ego_pose, dtype=float),
            np.array(self.ego_size, dtype=float),
            np.array(self.mean, dtype=float),
            np.array(self.cov, dtype=float),
            np.array(self.obstacle_size, dtype=float),
        )


def _case(name, ego_pose, ego_size, mean, cov, obstacle_size, seed):
    cov = np.asarray(cov, dtype=float)
    return Case(
        name,
        tuple(float(v) for v in ego_pose),
        tuple(float(v) for v in ego_size),
        tuple(float(v) for v in mean),
        tuple(tuple(float(v) for v in row) for row in cov),
        tuple(float(v) for v in obstacle_size),
        seed,
    )


def _hand(name, ego_pose, ego_size, rel, obstacle_size, alpha, gap, cov, seed, heading=None):
    """Hand-picked case: obstacle mean heading = ego heading + rel, placed by alpha/gap."""
    oh = ego_pose[2] + rel if heading is None else heading
    x, y = place(ego_pose, ego_size, oh, obstacle_size, alpha, gap)
    return _case(name, ego_pose, ego_size, (x, y, oh), cov, obstacle_size, seed)


def hand_cases():
    c = []
    c.append(_hand("H01_car_follow_touch_rel0", (0, 0, 0), CAR, 0.0, CAR, 0.0, 0.0, make_cov(0.5, 0.3, 0.05), 1001))
    c.append(
        _hand(
            "H02_sedan_follow_gap1_ego1.1_rhoxy0.6",
            (10, -4, 1.1),
            SEDAN,
            0.0,
            SEDAN,
            0.0,
            1.0,
            make_cov(0.8, 0.6, 0.1, rxy=0.6),
            1002,
        )
    )
    c.append(
        _hand(
            "H03_bus_car_side_touch_relpi2_rhoxy0.9",
            (3, 2, 0.3),
            BUS,
            PI / 2,
            CAR,
            PI / 2,
            0.0,
            make_cov(2.0, 2.0, 0.1, rxy=0.9),
            1003,
        )
    )
    c.append(
        _hand("H04_bus_bus_headon_relpi_gap1_sd3", (0, 0, -0.8), BUS, PI, BUS, 0.0, 1.0, make_cov(3.0, 3.0, 0.3), 1004)
    )
    c.append(
        _hand(
            "H05_car_van_relpi2-1e-3_rhoxh0.9",
            (1, 1, 0.7),
            CAR,
            PI / 2 - 1e-3,
            VAN,
            0.4,
            0.5,
            make_cov(1.0, 1.0, 0.3, rxh=0.9),
            1005,
        )
    )
    c.append(
        _hand(
            "H06_relpi+1e-4_hvar1e-8_touch",
            (-5, 3, 2.2),
            SEDAN,
            PI + 1e-4,
            TRUCK,
            0.0,
            0.0,
            make_cov(0.7, 0.7, 1e-4),
            1006,
        )
    )
    c.append(
        _case(
            "H07_mean_on_ego_bus_car_sd3_sh0.3", (2, -1, 0.25), BUS, (2, -1, 0.65), make_cov(3.0, 3.0, 0.3), CAR, 1007
        )
    )
    c.append(
        _hand("H08_car_car_sd0.05_gap0.02", (0, 0, 0.5), CAR, 0.0, CAR, 0.0, 0.02, make_cov(0.05, 0.05, 0.01), 1008)
    )
    ego = (0, 0, 1.3)
    alpha = math.atan2(CAR[1], CAR[0])  # towards the ego's front-left corner
    c.append(
        _hand(
            "H09_corner_diag_relpi4_sd0.05",
            ego,
            CAR,
            PI / 4,
            CAR,
            alpha,
            0.0,
            make_cov(0.05, 0.05, 0.01, rxy=-0.5),
            1009,
        )
    )
    c.append(
        _case(
            "H10_adjacent_lane_bus_car_rhoyh-0.9",
            (0, 0, 0),
            BUS,
            (1.0, 3.5, 0.0),
            make_cov(2.0, 1.0, 0.3, ryh=-0.9),
            CAR,
            1010,
        )
    )
    c.append(
        _hand(
            "H11_ego-2.5_rel3pi2_near",
            (0, 0, -2.5),
            VAN,
            1.5 * PI,
            BUS,
            -0.7,
            0.8,
            make_cov(1.5, 0.9, 0.2, rxy=-0.4, ryh=0.5),
            1011,
        )
    )
    c.append(
        _hand(
            "H12_rel-pi2+1e-6_touch",
            (4, 4, 2.9),
            TRUCK,
            -PI / 2 + 1e-6,
            SEDAN,
            2.0,
            0.0,
            make_cov(1.2, 0.4, 0.15, rxy=0.3),
            1012,
        )
    )
    c.append(
        _hand(
            "H13_unwrapped_headings_ego4_obs-5",
            (0, 0, 4.0),
            SEDAN,
            None,
            VAN,
            0.9,
            0.3,
            make_cov(0.9, 1.1, 0.25, rxh=-0.5),
            1013,
            heading=-5.0,
        )
    )
    c.append(_hand("H14_tail_gap2sd_rel0", (0, 0, -1.9), CAR, 0.0, CAR, 0.0, 2.0, make_cov(1.0, 0.5, 0.05), 1014))
    c.append(
        _hand(
            "H15_aniso_sx3_sy0.3_rhoxy-0.9",
            (0, 0, 0.6),
            SEDAN,
            0.35,
            BUS,
            -1.2,
            1.0,
            make_cov(3.0, 0.3, 0.1, rxy=-0.9),
            1015,
        )
    )
    c.append(
        _hand(
            "H16_all_corr_strong",
            (0, 0, -0.3),
            VAN,
            2.0,
            TRUCK,
            2.6,
            1.0,
            make_cov(2.0, 2.0, 0.3, rxy=0.9, rxh=0.8, ryh=0.8),
            1016,
        )
    )
    c.append(
        _case(
            "H17_bus_bus_overlap_offset_rel0",
            (0, 0, 0.0),
            BUS,
            (6.0, 1.5, 0.0),
            make_cov(2.5, 1.5, 0.2, rxy=0.5),
            BUS,
            1017,
        )
    )
    c.append(
        _hand(
            "H18_parallel_bus_heading_dominant",
            (0, 0, 0.9),
            BUS,
            0.0,
            BUS,
            PI / 2,
            0.3,
            make_cov(0.05, 0.05, 0.3),
            1018,
        )
    )
    c.append(
        _hand(
            "H19_ego_heading_pi_rel_pi2_exact",
            (0, 0, PI),
            CAR,
            PI / 2,
            BUS,
            0.0,
            0.3,
            make_cov(0.6, 1.8, 0.2, rxy=0.7, rxh=-0.6),
            1019,
        )
    )
    c.append(
        _hand("H20_ego-pi2_rel0_far_tail", (0, 0, -PI / 2), TRUCK, 0.0, CAR, 0.3, 6.0, make_cov(2.0, 2.0, 0.3), 1020)
    )
    return c


def random_cases(n=48, seed=20240611):
    rng = np.random.default_rng(seed)
    names = list(NAMED_SIZES)
    kinds = ["overlap", "touch", "near", "tail", "far"]
    kind_p = [0.2, 0.25, 0.3, 0.18, 0.07]
    out = []
    for i in range(n):

        def size():
            if rng.random() < 0.5:
                k = names[rng.integers(len(names))]
                return k, NAMED_SIZES[k]
            return "rnd", (float(rng.uniform(3.5, 12.0)), float(rng.uniform(1.6, 2.55)))

        ek, es = size()
        ok, osz = size()
        eh = float(rng.uniform(-PI, PI))
        r = rng.random()
        k = int(rng.integers(4))
        if r < 0.3:
            rel = (0.0, PI / 2, PI, -PI / 2)[k]
            rel_tag = ("0", "pi2", "pi", "-pi2")[k]
        elif r < 0.6:
            eps = float(rng.choice([1e-6, 1e-3, 0.02])) * float(rng.choice([-1.0, 1.0]))
            rel = k * PI / 2 + eps
            rel_tag = f"{k}pi2{eps:+.0e}"
        else:
            rel = float(rng.uniform(-PI, PI))
            rel_tag = f"{rel:.2f}"
        sx, sy = np.exp(rng.uniform(math.log(0.05), math.log(3.0), 2))
        u = rng.random()
        sh = 0.3 if u < 0.2 else (1e-4 if u < 0.3 else float(np.exp(rng.uniform(math.log(1e-3), math.log(0.3)))))
        while True:
            rxy = float(rng.choice([-0.9, 0.9])) if rng.random() < 0.25 else float(rng.uniform(-0.9, 0.9))
            rxh = float(rng.choice([-0.9, 0.9])) if rng.random() < 0.15 else float(rng.uniform(-0.9, 0.9))
            ryh = float(rng.uniform(-0.9, 0.9))
            corr = np.array([[1, rxy, rxh], [rxy, 1, ryh], [rxh, ryh, 1]])
            if np.linalg.eigvalsh(corr).min() > 0.02:
                break
        cov = make_cov(sx, sy, sh, rxy, rxh, ryh)
        kind = str(rng.choice(kinds, p=kind_p))
        alpha = float(rng.uniform(-PI, PI))
        ego_pose = (float(rng.uniform(-50, 50)), float(rng.uniform(-50, 50)), eh)
        oh = eh + rel
        t = touch_distance(ego_pose, es, oh, osz, alpha)
        spread = float(max(sx, sy))
        if kind == "overlap":
            gap = -float(rng.uniform(0.0, 0.9)) * t
        elif kind == "touch":
            gap = 0.0
        elif kind == "near":
            gap = float(rng.uniform(0.05, 1.5)) * spread
        elif kind == "tail":
            gap = float(rng.uniform(1.5, 3.0)) * spread
        else:
            gap = float(rng.uniform(4.0, 6.0)) * spread
        x = ego_pose[0] + (t + gap) * math.cos(eh + alpha)
        y = ego_pose[1] + (t + gap) * math.sin(eh + alpha)
        name = f"R{i:02d}_{kind}_{ek}-{ok}_rel{rel_tag}_sx{sx:.2f}_sy{sy:.2f}_sh{sh:.0e}_rxy{rxy:+.1f}_rxh{rxh:+.1f}"
        out.append(_case(name, ego_pose, es, (x, y, oh), cov, osz, 2000 + i))
    return out


CASES = hand_cases() + random_cases()
CASE_BY_NAME = {c.name: c for c in CASES}


@functools.lru_cache(maxsize=None)
def mc_reference(name):
    c = CASE_BY_NAME[name]
    return mc_collision_probability(*c.args(), seed=c.seed)


def all_mc_references() -> list[float]:
    """Every case's reference, computed on all CPUs (numpy releases the GIL; each case has its own seed,
    so the values do not depend on the threads)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        return list(pool.map(mc_reference, [c.name for c in CASES]))


@pytest.fixture(scope="session")
def mc_refs(tmp_path_factory) -> dict[str, float]:
    """Every case's reference by name, computed once per test run (:func:`all_mc_references`) and shared by
    pytest-xdist's workers (``conftest.shared_once``), not once per worker for the cases it runs."""

    def make(folder):
        refs = dict(zip([c.name for c in CASES], all_mc_references()))
        (folder / "references.json").write_text(json.dumps(refs))  # a float's repr reads back exactly

    return json.loads((shared_once(tmp_path_factory, "mc_references", make) / "references.json").read_text())


# --------------------------------------------------------------------------------------------
# Sanity of the reference itself
# --------------------------------------------------------------------------------------------


def test_the_separating_axis_tests_match_shapely_on_random_pairs():
    rng = np.random.default_rng(7)
    n = 2000
    sa = np.column_stack([rng.uniform(3.5, 12.0, n), rng.uniform(1.6, 2.55, n)])
    sb = np.column_stack([rng.uniform(3.5, 12.0, n), rng.uniform(1.6, 2.55, n)])
    pa = np.column_stack([rng.uniform(-20, 20, n), rng.uniform(-20, 20, n), rng.uniform(-PI, PI, n)])
    # place B around A so that roughly half the pairs overlap; some headings snapped to k*pi/2
    rel = rng.uniform(-PI, PI, n)
    snap = rng.random(n) < 0.3
    rel[snap] = rng.integers(0, 4, snap.sum()) * PI / 2 + rng.choice([0.0, 1e-6, -1e-3], snap.sum())
    r = rng.uniform(0.0, 1.0, n) * 0.5 * (np.hypot(*sa.T) + np.hypot(*sb.T))
    th = rng.uniform(-PI, PI, n)
    pb = np.column_stack([pa[:, 0] + r * np.cos(th), pa[:, 1] + r * np.sin(th), pa[:, 2] + rel])
    ours = sat_overlap(rect_corners(pa, sa), rect_corners(pb, sb))
    boxes = np.array([boxes_overlap(pa[i], sa[i], pb[i], sb[i]) for i in range(n)])
    ca, cb = corners_array(rect_corners(pa, sa)), corners_array(rect_corners(pb, sb))
    theirs = np.array([shapely.Polygon(ca[i]).intersects(shapely.Polygon(cb[i])) for i in range(n)])
    assert 500 < ours.sum() < n - 500, "the random pairs should mix overlapping and separate ones"
    assert np.array_equal(ours, theirs), np.flatnonzero(ours != theirs)[:10]
    assert np.array_equal(boxes, theirs), np.flatnonzero(boxes != theirs)[:10]
    # corners: lengths along the heading, widths across it
    assert np.allclose(np.linalg.norm(ca[:, 0] - ca[:, 1], axis=-1), sa[:, 0])
    assert np.allclose(np.linalg.norm(ca[:, 1] - ca[:, 2], axis=-1), sa[:, 1])
    assert np.allclose(np.arctan2(*(ca[:, 0] - ca[:, 1])[:, ::-1].T) % (2 * PI), pa[:, 2] % (2 * PI))


def test_mc_reference_matches_closed_form_axis_aligned():
    """Axis-aligned, parallel, independent x/y, no heading spread: a product of normal masses."""

    def phi(z):
        return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))

    es, osz = BUS, CAR
    mean = (7.0, 1.2, 0.0)
    sx, sy = 1.5, 0.8
    hx, hy = 0.5 * (es[0] + osz[0]), 0.5 * (es[1] + osz[1])
    exact = (phi((hx - mean[0]) / sx) - phi((-hx - mean[0]) / sx)) * (
        phi((hy - mean[1]) / sy) - phi((-hy - mean[1]) / sy)
    )
    got = mc_collision_probability((0, 0, 0), es, mean, make_cov(sx, sy, 0.0), osz, seed=99)
    se = math.sqrt(exact * (1 - exact) / N_MC)
    assert abs(got - exact) < 4 * se, (got, exact)


def test_case_list_spans_the_requirement(mc_refs):
    names = " ".join(c.name for c in CASES)
    for kind in ("overlap", "touch", "near", "tail", "far"):
        assert f"_{kind}_" in names
    sds = np.array([np.sqrt(np.diag(np.array(c.cov))) for c in CASES])
    assert sds[:, :2].max() >= 2.9 and sds[:, :2].min() <= 0.06 and sds[:, 2].max() >= 0.3
    corr = [np.array(c.cov)[0, 1] / (sds[i, 0] * sds[i, 1]) for i, c in enumerate(CASES)]
    assert max(np.abs(corr)) >= 0.89
    refs = [mc_refs[c.name] for c in CASES]
    assert sum(0.05 < p < 0.95 for p in refs) >= 25, "most cases should be informative"


# --------------------------------------------------------------------------------------------
# The function under test against the reference
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("case", [pytest.param(c, id=c.name) for c in CASES])
def test_collision_probability_matches_monte_carlo(case, mc_refs):
    collision_probability, _ = _risk()
    p = collision_probability(*case.args())
    p_mc = mc_refs[case.name]
    assert isinstance(p, float)
    assert math.isfinite(p) and 0.0 <= p <= 1.0
    assert abs(p - p_mc) <= TOL, f"p={p:.6f} mc={p_mc:.6f} err={p - p_mc:+.6f}"


@pytest.mark.parametrize(
    "ego_pose, obstacle_mean, sd, heading_sd",
    [
        ((0, 0, 0), (200.0, 0.0, 0.0), 3.0, 0.3),
        ((5, -3, 1.0), (5 - 40.0, -3 + 30.0, -2.0), 3.0, 0.3),
        ((0, 0, 0.4), (0.0, 30.0, 0.4 + PI / 2), 1.0, 1e-4),
        ((0, 0, 0), (1000.0, -1000.0, 0.7), 3.0, 0.3),
    ],
)
def test_far_away_is_negligible(ego_pose, obstacle_mean, sd, heading_sd):
    collision_probability, _ = _risk()
    cov = make_cov(sd, sd, heading_sd, rxy=0.5, rxh=0.3)
    p = collision_probability(
        np.array(ego_pose, float), np.array(BUS), np.array(obstacle_mean, float), cov, np.array(BUS)
    )
    assert 0.0 <= p < 1e-6


@pytest.mark.parametrize("ego_heading, rel", [(0.0, 0.0), (1.2, PI / 2), (-2.7, 0.9), (PI, PI)])
def test_mean_on_ego_with_tiny_covariance_is_certain(ego_heading, rel):
    collision_probability, _ = _risk()
    ego = np.array([3.0, -7.0, ego_heading])
    mean = np.array([3.0, -7.0, ego_heading + rel])
    cov = make_cov(1e-3, 1e-3, 1e-4, rxy=0.3)
    p = collision_probability(ego, np.array(CAR), mean, cov, np.array(CAR))
    assert 0.999 < p <= 1.0


def test_probabilities_stay_in_unit_interval_on_extreme_inputs():
    collision_probability, _ = _risk()
    rng = np.random.default_rng(31)
    for _ in range(60):
        ego = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-10, 10)])
        mean = np.array([rng.uniform(-15, 15), rng.uniform(-15, 15), rng.uniform(-10, 10)])
        sx, sy = rng.choice([0.05, 0.5, 3.0], 2)
        sh = rng.choice([1e-4, 0.05, 0.3])
        cov = make_cov(sx, sy, sh, rxy=rng.choice([-0.9, 0.0, 0.9]), rxh=rng.choice([-0.3, 0.3]))
        p = collision_probability(
            ego, np.array(BUS if rng.random() < 0.5 else CAR), mean, cov, np.array(BUS if rng.random() < 0.5 else CAR)
        )
        assert math.isfinite(p) and 0.0 <= p <= 1.0


@pytest.mark.parametrize(
    "name", ["H01_car_follow_touch_rel0", "H03_bus_car_side_touch_relpi2_rhoxy0.9", "H15_aniso_sx3_sy0.3_rhoxy-0.9"]
)
def test_swapping_ego_and_obstacle_without_heading_uncertainty(name):
    """With (almost) no heading spread, only the centre offset d = o - e is random; the swapped
    problem has offset -d ~ the same law mirrored, and A-at-0 vs B-at-d overlaps iff B-at-0 vs
    A-at-(-d). Both answers must be within TOL of the same MC reference."""
    collision_probability, _ = _risk()
    c = CASE_BY_NAME[name]
    ego, es, mean, cov, osz = c.args()
    cov = cov.copy()
    cov[2, :] = cov[:, 2] = 0.0
    cov[2, 2] = 1e-8
    p = collision_probability(ego, es, mean, cov, osz)
    swapped_mean = np.array([ego[0], ego[1], ego[2]])
    p_swap = collision_probability(mean.copy(), osz, swapped_mean, cov, es)
    p_mc = mc_collision_probability(ego, es, mean, cov, osz, seed=c.seed + 77)
    assert abs(p - p_mc) <= TOL and abs(p_swap - p_mc) <= TOL, (p, p_swap, p_mc)


# --------------------------------------------------------------------------------------------
# The batched form
# --------------------------------------------------------------------------------------------


def _stack(cases):
    return [np.stack(a) for a in zip(*(c.args() for c in cases))]


def test_batch_equals_scalar_elementwise():
    collision_probability, collision_probability_batch = _risk()
    picks = [CASES[i] for i in (0, 2, 4, 6, 8, 12, 15, 17, 21, 30, 40, 50)]
    batch = collision_probability_batch(*_stack(picks))
    assert np.shape(batch) == (len(picks),)
    for b, c in zip(batch, picks):
        assert abs(b - collision_probability(*c.args())) <= 1e-12, c.name
    # the same twelve cases as a (3, 4) grid
    grid = collision_probability_batch(*[a.reshape((3, 4) + a.shape[1:]) for a in _stack(picks)])
    assert np.shape(grid) == (3, 4)
    assert np.max(np.abs(np.asarray(grid).ravel() - np.asarray(batch))) <= 1e-12


def test_batch_many_ego_poses_against_one_obstacle():
    collision_probability, collision_probability_batch = _risk()
    rng = np.random.default_rng(41)
    ego = np.column_stack([rng.uniform(-12, 12, 40), rng.uniform(-6, 6, 40), rng.uniform(-PI, PI, 40)])
    mean = np.array([1.0, 0.5, 0.3])
    cov = make_cov(1.5, 1.0, 0.2, rxy=0.6, ryh=-0.4)
    out = collision_probability_batch(ego, np.array(SEDAN), mean, cov, np.array(BUS))
    assert np.shape(out) == (40,)
    for i in range(40):
        assert abs(out[i] - collision_probability(ego[i], np.array(SEDAN), mean, cov, np.array(BUS))) <= 1e-12
    assert np.all((np.asarray(out) >= 0) & (np.asarray(out) <= 1))


def test_batch_broadcasts_to_3_by_40():
    collision_probability, collision_probability_batch = _risk()
    rng = np.random.default_rng(43)
    ego = np.column_stack([rng.uniform(-10, 10, 40), rng.uniform(-10, 10, 40), rng.uniform(-PI, PI, 40)])
    means = np.array([[0.0, 0.0, 0.0], [4.0, -2.0, PI / 2], [-3.0, 5.0, 2.5]])[:, None, :]  # (3,1,3)
    covs = np.stack([make_cov(0.5, 0.5, 0.05), make_cov(3.0, 1.0, 0.3, rxy=0.9), make_cov(1.0, 2.0, 0.1, rxh=-0.8)])[
        :, None
    ]  # (3,1,3,3)
    osz = np.array([CAR, BUS, TRUCK])[:, None, :]  # (3,1,2)
    out = collision_probability_batch(ego, np.array(VAN), means, covs, osz)
    assert np.shape(out) == (3, 40)
    for j in range(3):
        for i in range(0, 40, 3):
            want = collision_probability(ego[i], np.array(VAN), means[j, 0], covs[j, 0], osz[j, 0])
            assert abs(out[j, i] - want) <= 1e-12, (j, i)

"""Latency-induced collision probability, LICP (pure numpy): the paper's Definition "Latency-Induced
Collision Probability".

``LICP(t, tau)``: the ego's pose at ``t + tau`` follows the plan it is executing, the obstacle's comes
from the tracker's state at ``t`` through the mixture prediction; the per-step collision probabilities
over the planning horizon after ``t + tau`` (40 steps of 0.01 s) are combined by their maximum (why:
``docs/risk.md``, "LICP"). With ``tau = 0`` it is the risk the latency-agnostic baseline perceives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from lavqa_sumo.core.config import check
from lavqa_sumo.core.jit import JIT, njit
from lavqa_sumo.ego.control import EgoPlan, EgoState, longitudinal_step
from lavqa_sumo.risk.collision import combine_obstacles, mixture_bounds, mixture_probabilities
from lavqa_sumo.risk.geometry import signed_rectangles_distance
from lavqa_sumo.risk.prediction import PredictionSpec, predict_mixture

__all__ = [
    "LICPSpec",
    "TrackedObstacle",
    "LICPResult",
    "ego_poses_after",
    "licp_from_poses",
    "latency_induced_collision_probability",
]


@dataclass(frozen=True)
class LICPSpec:
    """How LICP is evaluated."""

    horizon_steps: int = 40
    """Planning horizon after t_d, in steps (the paper: 40)."""
    step_s: float = 0.01
    """The simulation step [s] (``lavqa_sumo.sim.boundary.STEP_S``)."""
    closest_only: bool = False
    """Only the obstacle closest to the ego now (the paper's choice); default: any obstacle."""
    prune_steps: bool = False
    """Skip the steps that provably cannot hold the maximum (:func:`licp_from_poses`): the same value, bit for
    bit, with ``per_step`` NaN at the steps not evaluated; default: every step (the exhaustive evaluation)."""

    def __post_init__(self):
        check(1 <= self.horizon_steps <= 10_000, "horizon_steps", "must be in [1, 10000]")
        check(0 < self.step_s <= 1, "step_s", "must be in (0, 1]")


@dataclass(frozen=True, eq=False)
class TrackedObstacle:
    """What the risk layer knows of an obstacle at time t: the tracker's state and the paths it can take."""

    mean5: np.ndarray
    """``(x, y, heading, speed, yaw_rate)`` estimate."""
    cov5: np.ndarray
    size: tuple[float, float]
    """``(length_m, width_m)``."""
    paths: tuple = ()


@dataclass(frozen=True, eq=False)
class LICPResult:
    value: float
    """LICP: the maximum over the horizon of the per-step collision probability."""
    per_step: np.ndarray
    """(H,) per-step probability (all obstacles combined)."""
    ego_poses: np.ndarray
    """(H, 3) ego poses from t_d on."""


def ego_poses_after(
    reference, state: EgoState, plan: EgoPlan, limits, step_s: float, delay_steps: int, horizon_steps: int
) -> np.ndarray:
    """Ego poses (H, 3) at ``t_d = t + delay_steps * dt`` and the ``horizon_steps - 1`` steps after it.

    Up to ``t_d`` the ego executes ``plan`` (what it is doing while the answer is on its way); from
    ``t_d`` on it carries on with its maneuver (``EgoPlan.CONTINUE``): the risk being asked about.
    When the ego is on its reference and carrying on anyway, the arc lengths are read off the
    reference (:meth:`~lavqa_sumo.reference.ReferenceTrajectory.continue_from`) instead of stepping.
    A withheld maneuver (``plan.straight_from_s_m``) is stepped here: once the ego is past its pivot it
    cannot take up its maneuver again, so it keeps braking straight on (``EgoPlan.off_path``), and the
    poses are on the plan's path (:meth:`~lavqa_sumo.ego.reference.ReferenceTrajectory.poses_on`).
    """
    if plan.straight_from_s_m is not None:
        return _withheld_poses(reference, state, plan, limits, step_s, delay_steps, horizon_steps)
    if _use_kernel:
        return _ego_poses_kernel(
            float(state.s_m),
            float(state.v_mps),
            math.nan if plan.brake_mps2 is None else float(plan.brake_mps2),
            math.nan if plan.stop_s_m is None else float(plan.stop_s_m),
            reference.s_m,
            reference.speed_mps,
            reference.pose,
            limits.accel_mps2 * (1 + 1e-9) + 1e-9,
            float(limits.decel_mps2),
            float(limits.emergency_decel_mps2),
            float(step_s),
            float(reference.step_s),
            limits.accel_mps2 * step_s * (1 + 1e-6) + 1e-6,
            -limits.emergency_decel_mps2 * step_s * (1 + 1e-6) - 1e-6,
            int(delay_steps),
            int(horizon_steps),
        )
    s_list = None
    if (not plan.is_stop or delay_steps == 0) and abs(step_s - reference.step_s) < 1e-12:
        ahead = reference.continue_from(state.s_m, state.v_mps, delay_steps + horizon_steps - 1)
        if ahead is not None:  # and the recording keeps within the limits the controller applies
            speeds = np.diff(np.concatenate([[state.s_m], ahead])) / step_s
            dv = np.diff(np.concatenate([[state.v_mps], speeds]))
            if not (
                np.all(dv <= limits.accel_mps2 * step_s * (1 + 1e-6) + 1e-6)
                and np.all(dv >= -limits.emergency_decel_mps2 * step_s * (1 + 1e-6) - 1e-6)
            ):
                ahead = None
        if ahead is not None:
            s_list = np.concatenate([[state.s_m], ahead])[delay_steps:]
    if s_list is None:
        for _ in range(delay_steps):
            state = longitudinal_step(state, plan, reference, limits, step_s)
        s_list = np.empty(horizon_steps)
        for h in range(horizon_steps):
            s_list[h] = state.s_m
            state = longitudinal_step(state, EgoPlan.CONTINUE, reference, limits, step_s)
    return reference.poses_at(s_list)


def _withheld_poses(reference, state, plan, limits, step_s, delay_steps, horizon_steps) -> np.ndarray:
    """:func:`ego_poses_after` for a plan that withholds the maneuver (stepped in Python)."""
    for _ in range(delay_steps):
        state = longitudinal_step(state, plan, reference, limits, step_s)
    after = plan if plan.off_path(state.s_m) else EgoPlan.CONTINUE
    s_list = np.empty(horizon_steps)
    for h in range(horizon_steps):
        s_list[h] = state.s_m
        state = longitudinal_step(state, after, reference, limits, step_s)
    return reference.poses_on(s_list, plan.straight_from_s_m if after is plan else None)


_use_kernel = JIT


@njit
def _ego_poses_kernel(
    s0, v0, brake, stop, ref_s, ref_v, ref_pose, a_max, decel, emerg, dt, ref_dt, dv_hi, dv_lo, delay, horizon
):  # pragma: no cover - compiled
    """:func:`ego_poses_after` in loops for numba, the same arithmetic in the same order, so the same bits:
    the reference's own arc lengths where the ego is on it and carrying on
    (:meth:`~lavqa_sumo.ego.reference.ReferenceTrajectory.continue_from`, its speed changes within the
    limits ``dv_lo``..``dv_hi`` per step), else :func:`~lavqa_sumo.ego.control.longitudinal_step` stepped
    (``brake``/``stop``: the plan's fields, NaN where unset; ``a_max``: the controller's acceleration
    bound), then :meth:`~lavqa_sumo.ego.reference.ReferenceTrajectory.poses_at`."""
    n_ref = ref_s.shape[0]
    is_stop = not (math.isnan(brake) and math.isnan(stop))
    s_list = np.empty(horizon)
    done = False
    if (not is_stop or delay == 0) and abs(dt - ref_dt) < 1e-12:
        n = delay + horizon - 1
        i = np.searchsorted(ref_s, s0, side="right") - 1
        if i >= 0 and abs(ref_s[i] - s0) <= 1e-9 and abs(ref_v[i] - v0) <= 1e-9:
            seq = np.empty(n + 1)  # s0, then the n arc lengths ahead
            seq[0] = s0
            off = s0 - ref_s[i]
            for k in range(n):
                j = i + 1 + k
                if j < n_ref:
                    seq[k + 1] = ref_s[j] + off
                else:
                    seq[k + 1] = (ref_s[n_ref - 1] + ref_v[n_ref - 1] * ref_dt * (j - n_ref + 1)) + off
            ok = True
            prev_v = v0
            for k in range(n):
                speed = (seq[k + 1] - seq[k]) / dt
                dv = speed - prev_v
                if not (dv <= dv_hi and dv >= dv_lo):
                    ok = False
                    break
                prev_v = speed
            if ok:
                for h in range(horizon):
                    s_list[h] = seq[delay + h]
                done = True
    if not done:
        s, v = s0, v0
        for k in range(delay + horizon):
            if k >= delay:
                s_list[k - delay] = s
                if k == delay + horizon - 1:
                    break
            carry_on = k >= delay
            if not carry_on and not math.isnan(brake):
                a = -min(brake, v / dt)
            elif carry_on or math.isnan(stop):
                if s >= ref_s[n_ref - 1]:
                    target = ref_v[n_ref - 1]
                else:
                    i = np.searchsorted(ref_s, s, side="right") - 1
                    i = min(max(i, 0), n_ref - 2)
                    target = ref_v[i + 1]
                a = (target - v) / dt
                a = min(max(a, -emerg), a_max)
            else:
                gap = stop - s
                if v <= 0.0:
                    d = 0.0
                elif gap <= 0.0:
                    d = math.inf
                else:
                    d = v * v / (2.0 * gap)
                a = -min(d, emerg)
                if v <= decel * dt:
                    a = -v / dt
            v_new = max(0.0, v + a * dt)
            s, v = s + v_new * dt, v_new
    poses = np.empty((horizon, 3))
    for h in range(horizon):
        q = s_list[h]
        i = np.searchsorted(ref_s, q, side="right") - 1
        i = min(max(i, 0), n_ref - 2)
        ds = ref_s[i + 1] - ref_s[i]
        f = 0.0 if ds <= 0 else min(max((q - ref_s[i]) / ds, 0.0), 1.0)
        for c in range(3):
            poses[h, c] = ref_pose[i, c] + f * (ref_pose[i + 1, c] - ref_pose[i, c])
    return poses


def licp_from_poses(
    ego_poses,
    ego_size,
    obstacles,
    t0_s: float,
    spec: LICPSpec = LICPSpec(),
    prediction: PredictionSpec = PredictionSpec(),
) -> LICPResult:
    """LICP for given ego poses at ``t0_s, t0_s + dt, ...`` after the tracker's time (``t0_s = tau``).

    With ``spec.prune_steps`` (compiled kernels only) the steps that cannot hold the maximum are skipped
    (:func:`_pruned`): the same LICP, bit for bit (a test checks it against the exhaustive evaluation)."""
    ego_poses = np.asarray(ego_poses, dtype=float)
    h = ego_poses.shape[0]
    t = t0_s + np.arange(h) * spec.step_s
    if spec.closest_only and len(obstacles) > 1:
        d = [np.hypot(o.mean5[0] - ego_poses[0, 0], o.mean5[1] - ego_poses[0, 1]) for o in obstacles]
        obstacles = [obstacles[int(np.argmin(d))]]
    mixes = [predict_mixture(o.mean5, o.cov5, o.paths, t, prediction) for o in obstacles]
    sizes = [o.size for o in obstacles]
    if spec.prune_steps and JIT and h > PRUNE_FIRST_STEPS and obstacles and prediction.score == "exact":
        pruned = _pruned(ego_poses, ego_size, mixes, sizes)
        if pruned is not None:
            return pruned
    if prediction.score == "phi":
        scale = prediction.phi_scale_m
        probs = [phi_scores(ego_poses, ego_size, mix.means, size, scale) for mix, size in zip(mixes, sizes)]
    else:
        probs = [mixture_probabilities(ego_poses, ego_size, m.means, m.covs, size) for m, size in zip(mixes, sizes)]
    per_step = _combined(mixes, probs, h)
    return LICPResult(float(per_step.max()) if h else 0.0, per_step, ego_poses)


def phi_scores(ego_poses, ego_size, means, obstacle_size, scale_m: float) -> np.ndarray:
    """The co-author's harness's score of each mode's predicted step (J, H): ``Phi(-d / scale_m)`` of the
    signed distance ``d`` between the ego's box at each of ``ego_poses`` (H, 3) and the mode's mean box
    (``means`` (J, H, 3)), :func:`~lavqa_sumo.risk.geometry.signed_rectangles_distance` (``PredictionSpec.score
    = "phi"``)."""
    d = signed_rectangles_distance(np.asarray(ego_poses)[None], ego_size, means, obstacle_size)
    return ndtr(-d / scale_m)


PRUNE_FIRST_STEPS = 4
""":func:`_pruned` evaluates the steps of the largest bounds first, this many, for its threshold."""


def _combined(mixes, probs, h: int) -> np.ndarray:
    """The per-step LICP (H,) of the obstacles' mixtures from their elements' probabilities (J, H) each."""
    return np.broadcast_to(combine_obstacles(mix.weights @ p for mix, p in zip(mixes, probs)), (h,))


def _pruned(ego_poses, ego_size, mixes, sizes) -> LICPResult | None:
    """LICP by branch and bound over the horizon's steps (the paper's soft truncation, l.374-380, made exact):

    1. every element's upper bound (:func:`~lavqa_sumo.risk.collision.mixture_bounds`: from the whitened
       distance of its conditional means to the footprints), combined per step as the probabilities are
       (mixture weights, then ``1 - prod(1 - p)``), with room for rounding: ``ub`` (H,);
    2. the ``PRUNE_FIRST_STEPS`` steps of the largest ``ub`` evaluated: their largest LICP ``lower``;
    3. every step with ``ub >= lower`` evaluated; the others cannot hold the maximum (it is at least
       ``lower``, and theirs at most ``ub``).

    The evaluated steps' elements are those of the exhaustive evaluation (the same kernel, each element
    on its own) and are combined in arrays of its shape, the others 0: the steps' values, and so the
    maximum, are its bits (measured: a column of ``weights @ p`` does not depend on the other columns or
    the arrays' alignment). ``per_step`` is NaN where not evaluated. None (evaluate every step) where a
    bound is not finite."""
    h = ego_poses.shape[0]
    ub_each = []
    for mix, size in zip(mixes, sizes):
        bound = mix.weights @ mixture_bounds(ego_poses, ego_size, mix.means, mix.covs, size)
        ub_each.append(np.minimum(1.0, bound * (1 + 1e-9) + 1e-14))
    ub = np.broadcast_to(combine_obstacles(ub_each), (h,)) * (1 + 1e-9) + 1e-14
    if not np.all(np.isfinite(ub)):
        return None
    done = np.zeros(h, dtype=bool)
    done[np.argsort(-ub, kind="stable")[:PRUNE_FIRST_STEPS]] = True
    probs = [mixture_probabilities(ego_poses, ego_size, m.means, m.covs, size, done) for m, size in zip(mixes, sizes)]
    per = _combined(mixes, probs, h)
    lower = float(per[done].max())
    if not math.isfinite(lower):
        return None
    more = (ub >= lower * (1 - 1e-9)) & ~done
    if more.any():
        for mix, size, p in zip(mixes, sizes, probs):
            mixture_probabilities(ego_poses, ego_size, mix.means, mix.covs, size, more, out=p)
        per = _combined(mixes, probs, h)
        done |= more
    return LICPResult(float(per[done].max()), np.where(done, per, np.nan), ego_poses)


def latency_induced_collision_probability(
    tau_s: float,
    reference,
    ego_state: EgoState,
    plan: EgoPlan,
    limits,
    ego_size,
    obstacles,
    spec: LICPSpec = LICPSpec(),
    prediction: PredictionSpec = PredictionSpec(),
) -> LICPResult:
    """``LICP(t, tau)`` (paper, Definition "Latency-Induced Collision Probability").

    ``ego_state``/``plan``: the ego at time t and what it is executing; ``obstacles``: the tracker's
    states at t (:class:`TrackedObstacle`). ``tau_s`` is rounded to whole steps.
    """
    delay = int(round(tau_s / spec.step_s))
    poses = ego_poses_after(reference, ego_state, plan, limits, spec.step_s, delay, spec.horizon_steps)
    return licp_from_poses(poses, ego_size, obstacles, delay * spec.step_s, spec, prediction)

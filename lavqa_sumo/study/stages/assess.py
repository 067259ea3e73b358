"""Assess: the latency-induced collision probability (and the time to collision) at one step.

Two jobs, both against the tracked road users (:class:`~lavqa_sumo.study.stages.track.Tracks`):

* :meth:`Assess.series`: LICP(t, tau) (the paper's Eq. for P_c at t + tau, :func:`lavqa_sumo.risk.licp.
  latency_induced_collision_probability`) for each recorded latency, every ``every_steps`` steps, at the
  trial's LICP horizon: the series a trial records (``TrialResult.licp``);
* :meth:`Assess.scene`: the :class:`~lavqa_sumo.decision.methods.Scene` a method is handed, whose
  ``risk(tau_s, plan)`` (LICP at the operator's horizon) and ``ttc(tau_s, plan)``
  (:func:`lavqa_sumo.risk.ttc.time_to_collision`) are evaluated only when the method asks, and memoised.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from lavqa_sumo.decision.methods import Scene
from lavqa_sumo.ego.control import EgoPlan
from lavqa_sumo.risk.licp import LICPSpec, ego_poses_after, latency_induced_collision_probability, licp_from_poses
from lavqa_sumo.risk.ttc import TTCSpec, time_to_collision
from lavqa_sumo.study.stages.sense import Sensed
from lavqa_sumo.study.stages.track import Tracks

__all__ = ["Assess", "StepScene", "risk_function", "ttc_function"]

NO_SCENE = Scene()


def risk_function(ref, state, limits, ego_size, users, licp_spec, prediction):
    """``risk(tau_s, plan)``: LICP(t, tau) against the tracked road users at this step, memoised;
    ``users(within_s)`` gives those that could reach the ego within ``tau + horizon``."""
    memo = {}
    horizon_s = licp_spec.horizon_steps * licp_spec.step_s

    def risk(tau_s: float, plan: EgoPlan) -> float:
        key = (round(tau_s / licp_spec.step_s), plan)
        if key not in memo:
            obstacles = [u.get() for u in users(tau_s + horizon_s)]
            memo[key] = (
                latency_induced_collision_probability(
                    tau_s, ref, state, plan, limits, ego_size, obstacles, licp_spec, prediction
                ).value
                if obstacles
                else 0.0
            )
        return memo[key]

    return risk


def ttc_function(ref, state, limits, ego_size, users, ttc_spec, prediction):
    """``ttc(tau_s, plan)``: TTC(t, tau) against the tracked road users at this step, memoised (as
    :func:`risk_function`); ``users(within_s)`` gives those that could reach the ego within
    ``tau + horizon``."""
    memo = {}

    def ttc(tau_s: float, plan: EgoPlan) -> float:
        key = (round(tau_s / ref.step_s), plan)
        if key not in memo:
            obstacles = [u.get() for u in users(tau_s + ttc_spec.horizon_s)]
            memo[key] = time_to_collision(tau_s, ref, state, plan, limits, ego_size, obstacles, ttc_spec, prediction)
        return memo[key]

    return ttc


class StepScene(Scene):
    """The :class:`~lavqa_sumo.decision.methods.Scene` of one step, about the road user ``about`` (its
    position covariance ``cov``): its standard deviation and its ``risk``/``ttc``/``stale_risk`` functions
    are made when a method first reads them, not every step (most steps a method reads only
    ``obstacle_ids``: outside its question window, or with a question in flight). The same values as made
    at once: the functions are made from the same step's state, and they were lazy already."""

    _cov: np.ndarray
    _from: tuple
    _sd: tuple[float, ...] | None
    _fns: tuple | None

    def __init__(self, about: str, cov, assess: "Assess", tracks: Tracks, ego, state):  # noqa: D107
        set_ = object.__setattr__  # a frozen dataclass: its fields are set as its own __init__ sets them
        set_(self, "obstacle_ids", (about,))
        set_(self, "_cov", cov)
        set_(self, "_from", (assess, tracks, ego, state))
        set_(self, "_sd", None)
        set_(self, "_fns", None)

    @property  # type: ignore[override]
    def position_sd_m(self) -> tuple[float, ...]:
        """The larger standard deviation of the position estimate (the larger axis of its 2 x 2)."""
        sd = self._sd
        if sd is None:
            cov = self._cov
            a, b, c = cov[0, 0], cov[0, 1], cov[1, 1]
            sd = (float(np.sqrt(0.5 * (a + c) + np.hypot(0.5 * (a - c), b))),)
            object.__setattr__(self, "_sd", sd)
        return sd

    def _made(self) -> tuple:
        fns = self._fns
        if fns is None:
            assess, tracks, ego, state = self._from
            fns = assess._functions(tracks, ego, state)
            object.__setattr__(self, "_fns", fns)
        return fns

    @property  # type: ignore[override]
    def risk(self):
        return self._made()[0]

    @property  # type: ignore[override]
    def ttc(self):
        return self._made()[1]

    @property  # type: ignore[override]
    def stale_risk(self):
        return self._made()[2]

    @property  # type: ignore[override]
    def stale_ttc(self):
        return self._made()[3]


class Assess:
    """The risk of a trial's ego (reference ``ref``, acceleration ``limits``) against its tracks.

    ``taus_s``/``every_steps``/``licp_spec``: the recorded series (none when ``taus_s`` is empty);
    ``operator_licp``: the LICP a method's scene evaluates (the operator's horizon); ``prediction``: the
    scenario's :class:`~lavqa_sumo.risk.prediction.PredictionSpec`; ``stale_steps``: how many steps of
    past tracks the scene's ``stale_risk`` may look back (0: it sees nobody), ``stale_ahead_steps`` how far
    past their time it may predict them (the perception placement's LAVQA). Each :meth:`scene` call is
    one step of that history.
    """

    def __init__(
        self,
        ref,
        limits,
        prediction,
        taus_s,
        every_steps: int,
        licp_spec: LICPSpec,
        operator_licp,
        step_s,
        stale_steps: int = 0,
        stale_ahead_steps: int = 0,
    ):
        self.ref, self.limits, self.prediction = ref, limits, prediction
        self.taus_s = tuple(float(t) for t in taus_s)
        self.every_steps = int(every_steps)
        self.licp_spec = licp_spec
        self.operator_licp = operator_licp
        self.ttc_spec = TTCSpec(step_s=step_s)
        self._not_evaluated = np.full(len(self.taus_s), np.nan)
        self.stale_steps = int(stale_steps)
        self.stale_ahead_steps = int(stale_ahead_steps)
        self._past: deque[list] = deque(maxlen=self.stale_steps + 1)  # each step's LazyTracked users, newest last

    def series(self, sensed: Sensed, tracks: Tracks | None, state, plan: EgoPlan) -> np.ndarray:
        """LICP(t, tau) for each of ``taus_s`` at step ``sensed.k`` (0 with nobody tracked; NaN where the
        step is not one of every ``every_steps``)."""
        if tracks is None or not tracks.any:
            return np.zeros(len(self.taus_s))  # nobody in the network: no risk
        if sensed.k % self.every_steps or (tracks.obstacle is None and tracks.others is None):
            return self._not_evaluated
        users = tracks.users(sensed.ego, state.v_mps)
        h_s = self.licp_spec.horizon_steps * self.licp_spec.step_s
        vals = []
        for tau in self.taus_s:
            obstacles = [u.get() for u in users(tau + h_s)]
            vals.append(
                latency_induced_collision_probability(
                    tau, self.ref, state, plan, self.limits, sensed.ego.size, obstacles, self.licp_spec, self.prediction
                ).value
                if obstacles
                else 0.0
            )
        return np.array(vals)

    def scene(self, sensed: Sensed, tracks: Tracks | None, state) -> Scene:
        """The method's :class:`Scene`: the road user the question is about (the designated obstacle, else
        the closest other tracked one), the larger standard deviation of its position estimate, and
        ``risk``/``ttc`` on demand; the empty scene with nobody tracked."""
        if self.stale_steps:
            self._remember(tracks, sensed, state)
        if tracks is None:
            return NO_SCENE
        ego = sensed.ego
        if tracks.obstacle is not None and sensed.obstacle is not None:
            about, cov = sensed.obstacle.vehicle_id, tracks.obstacle.cov5
        elif tracks.others is not None and tracks.others.trackers:
            about = tracks.others.closest((ego.x_m, ego.y_m))
            cov = tracks.others.trackers[about].P
        else:
            return NO_SCENE
        return StepScene(about, cov, self, tracks, ego, state)

    def _functions(self, tracks: Tracks, ego, state) -> tuple:
        """``(risk, ttc, stale_risk, stale_ttc)`` of a step's scene."""
        users = tracks.users(ego, state.v_mps)
        risk = risk_function(self.ref, state, self.limits, ego.size, users, self.operator_licp, self.prediction)
        ttc = ttc_function(self.ref, state, self.limits, ego.size, users, self.ttc_spec, self.prediction)
        if not self.stale_steps:
            return risk, ttc, NO_SCENE.stale_risk, NO_SCENE.stale_ttc
        return risk, ttc, self._stale_risk(state, ego.size), self._stale_ttc(state, ego.size)

    def _remember(self, tracks: Tracks | None, sensed: Sensed, state) -> None:
        """This step's tracked users (their :class:`~lavqa_sumo.study.stages.track.LazyTracked` states,
        which the tracker never writes into afterwards), for a later ``stale_risk``: those that could reach
        the ego within the operator's horizon. Their map matching waits until a ``stale_risk`` needs
        them (most steps' never do: a question looks back ``stale_steps`` steps once)."""
        if tracks is None or not tracks.any:
            self._past.append([])
            return
        h_s = self.operator_licp.horizon_steps * self.operator_licp.step_s
        if self.stale_ahead_steps:  # predicted that much further, and the ego has moved on meanwhile
            h_s = max(h_s, self.ttc_spec.horizon_s) + 2 * self.stale_ahead_steps * self.operator_licp.step_s
        self._past.append(tracks.users(sensed.ego, state.v_mps)(h_s))

    def _seen(self, steps: int) -> list:
        """The users as tracked ``steps`` steps ago (nobody before the first step, or beyond ``stale_steps``)."""
        past = self._past
        return [u.get() for u in past[-1 - int(steps)]] if 0 <= steps < len(past) else []

    def _stale_risk(self, state, ego_size):
        """``stale_risk(steps, plan, ahead_steps=0)`` of this step: LICP(t, 0) of the ego from now against
        the users as tracked ``steps`` steps ago (:meth:`_seen`), their prediction from then shifted
        ``ahead_steps`` further (``t0 = ahead`` in :func:`~lavqa_sumo.risk.licp.licp_from_poses`),
        memoised."""
        memo: dict = {}
        spec = self.operator_licp

        def stale_risk(steps: int, plan: EgoPlan, ahead_steps: int = 0) -> float:
            key = (int(steps), plan, int(ahead_steps))
            if key not in memo:
                seen = self._seen(steps)
                if not seen:
                    memo[key] = 0.0
                elif not ahead_steps:
                    memo[key] = latency_induced_collision_probability(
                        0.0, self.ref, state, plan, self.limits, ego_size, seen, spec, self.prediction
                    ).value
                else:
                    poses = ego_poses_after(self.ref, state, plan, self.limits, spec.step_s, 0, spec.horizon_steps)
                    t0_s = int(ahead_steps) * spec.step_s
                    memo[key] = licp_from_poses(poses, ego_size, seen, t0_s, spec, self.prediction).value
            return memo[key]

        return stale_risk

    def _stale_ttc(self, state, ego_size):
        """``stale_ttc(steps, plan, ahead_steps=0)`` of this step: the time to collision of the ego from
        now against the users as tracked ``steps`` steps ago, their prediction shifted ``ahead_steps``
        further (:func:`~lavqa_sumo.risk.ttc.time_to_collision`'s ``ahead_s``), memoised."""
        memo: dict = {}

        def stale_ttc(steps: int, plan: EgoPlan, ahead_steps: int = 0) -> float:
            key = (int(steps), plan, int(ahead_steps))
            if key not in memo:
                seen = self._seen(steps)
                memo[key] = time_to_collision(
                    0.0,
                    self.ref,
                    state,
                    plan,
                    self.limits,
                    ego_size,
                    seen,
                    self.ttc_spec,
                    self.prediction,
                    ahead_s=int(ahead_steps) * self.ref.step_s,
                )
            return memo[key]

        return stale_ttc

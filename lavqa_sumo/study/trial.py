"""One closed-loop trial: the ego follows its reference under a method's plans while SUMO steps.

The loop is plain Python over the :mod:`lavqa_sumo.simulator` boundary, with integer step indices:

1. draw the start conditions from the trial's ``numpy.random.Generator``;
2. fetch (or record) the ego's reference trajectory for its start condition;
3. each step: read the world, (for the operator methods) observe and track the obstacle and hand the
   method a :class:`~lavqa_sumo.decision.methods.Scene` with LICP on demand, ask the method for a plan, advance
   the longitudinal controller, command the ego to the reference pose at its new arc length, step the
   simulator;
4. judge collisions on every step's true footprints (oriented rectangles from SUMO's poses and the
   vehicle types' sizes), beside SUMO's own collision reports.

A trial ends when the ego reaches the end of its reference path, or at the time limit (the reference's
duration plus ``trial.extra_time_s``).
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass, field, replace
from typing import Any, Callable, NamedTuple

import numpy as np

from lavqa_sumo.decision.latency import LATENCY_STREAM, LatencyModel
from lavqa_sumo.decision.methods import OperatorSpec, Scene, make_method
from lavqa_sumo.decision.vqa import Question, describe_vehicle
from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits, longitudinal_step
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.geometry import footprint_series
from lavqa_sumo.risk.licp import LICPSpec, TrackedObstacle, latency_induced_collision_probability
from lavqa_sumo.risk.tracking import CTRVTracker, observe
from lavqa_sumo.risk.ttc import TTCSpec, time_to_collision
from lavqa_sumo.scenario.load import Scenario, StartConditions, draw_start_conditions
from lavqa_sumo.sim.boundary import EGO_ID, STEP_S, PlaceEgo, SimulationError, Simulator, TrialSetup, VehicleSpawn
from lavqa_sumo.study.arrival import arrival_start
from lavqa_sumo.study.obstacle import obstacle_rng, ou_speed_profile
from lavqa_sumo.study.reference import reference_for

__all__ = [
    "TrialConfig",
    "TrialResult",
    "run_trial",
    "replay_commands",
    "trial_setup",
    "trial_seed",
    "OBSTACLE_ID",
    "SeenUser",
    "StepView",
    "STEP_S",
]

OBSTACLE_ID = "obstacle"


def trial_seed(base_seed: int, scenario_name: str, trial: int) -> int:
    """The seed of trial ``trial`` of a scenario: the same for every method and latency (paired trials).

    Derived with ``numpy.random.SeedSequence`` from the sweep's seed, the scenario's name and the trial
    index; a 31-bit integer, so it is also a valid SUMO ``--seed``.
    """
    name_key = [b for b in scenario_name.encode("utf-8")]
    ss = np.random.SeedSequence([int(base_seed), int(trial), len(name_key), *name_key])
    return int(ss.generate_state(1, dtype=np.uint32)[0] >> 1)


@dataclass
class TrialResult:
    """The outcome of one trial: ``row`` is its line of ``trials.csv``; the arrays are the time series."""

    row: dict
    start: StartConditions
    reference: ReferenceTrajectory
    ego_pose: np.ndarray = field(repr=False)
    """(K, 3) ego centre pose per step."""
    obstacle_pose: np.ndarray = field(repr=False)
    """(K, 3) obstacle centre pose per step, NaN while it is not in the network."""
    overlap: np.ndarray = field(repr=False)
    """(K,) bool: footprints overlap at that step."""
    distance_m: np.ndarray = field(repr=False)
    """(K,) footprint distance [m], NaN without obstacle."""
    estimate: np.ndarray | None = field(default=None, repr=False)
    """(K, 5) the EKF's state estimate per step (NaN before the obstacle is seen); with ``track``."""
    estimate_cov: np.ndarray | None = field(default=None, repr=False)
    """(K, 5, 5) its covariance."""
    risk_taus_s: tuple = ()
    licp: np.ndarray | None = field(default=None, repr=False)
    """(K, len(risk_taus_s)) LICP(t, tau) per step and latency (NaN where not evaluated)."""
    ego_commands: np.ndarray | None = field(default=None, repr=False)
    """(K - 1, 4) the ``PlaceEgo`` command of each step, ``(x, y, heading, speed)`` (for replays)."""
    others: list | None = field(default=None, repr=False)
    """Per step, a tuple of :class:`SeenUser`: every road user but the ego and the designated obstacle;
    with ``TrialConfig.record_others``."""

    def series(self, name: str) -> np.ndarray:
        """A recorded series (``estimate``, ``estimate_cov``, ``licp``); an error where the trial's
        :class:`TrialConfig` did not ask for it (``track``, ``risk_taus_s``)."""
        value = getattr(self, name)
        if value is None:
            raise ValueError(f"the trial did not record {name} (TrialConfig.track / risk_taus_s)")
        return value


@dataclass(frozen=True)
class SeenUser:
    """A road user other than the ego and the designated obstacle at one step: its true footprint and,
    when it is in sensor range, its track."""

    user_id: str
    vclass: str
    pose: tuple
    """``(x_m, y_m, heading_rad)`` of its centre, the truth."""
    size: tuple
    """``(length_m, width_m)``."""
    estimate: np.ndarray | None = None
    """(5,) its EKF state, None out of sensor range."""
    estimate_cov: np.ndarray | None = None

    def tracked(self, graph) -> TrackedObstacle | None:
        """Its track as the risk saw it in the trial (None out of sensor range)."""
        if self.estimate is None:
            return None
        return _LazyTracked(self.estimate, self.estimate_cov, self.size, graph, self.vclass != "pedestrian").get()


class _LazyTracked:
    """The tracker's state at one step; its map-matched paths are looked up only if the risk is asked."""

    def __init__(self, mean5, cov5, size, graph, on_roads: bool = True):
        self.mean5, self.cov5, self.size, self._graph = mean5, cov5, size, graph
        self._tracked: TrackedObstacle | None = None
        self.on_roads = on_roads
        """False for a pedestrian: predicted at constant velocity, not along the road network."""

    def get(self) -> TrackedObstacle:
        if self._tracked is None:
            lane = self._graph.match(*self.mean5[:3]) if self.on_roads else None
            self._tracked = TrackedObstacle(self.mean5, self.cov5, self.size, self._graph.paths(lane) if lane else ())
        return self._tracked


class _OtherTracks:
    """Every road user other than the designated obstacle within the sensor range
    (``perception.range_m``): observed with noise and tracked, one EKF each (association by SUMO id), its
    track born when it comes into range and retired when it leaves. Each has its own noise stream of the
    trial's seed, so the designated obstacle's observations are the same with or without them.
    Pedestrians are predicted at constant velocity; vehicles and cyclists along the network."""

    def __init__(self, seed: int, spec, graph):
        self.seed, self.spec, self.graph = int(seed), spec, graph
        self.trackers: dict[str, CTRVTracker] = {}
        self.rngs: dict[str, np.random.Generator] = {}
        self.info: dict[str, tuple] = {}

    def update(self, ego, users, step_s: float) -> None:
        seen = set()
        for u in users:
            if u.vehicle_id == OBSTACLE_ID or np.hypot(u.x_m - ego.x_m, u.y_m - ego.y_m) > self.spec.perception.range_m:
                continue
            uid = u.vehicle_id
            rng = self.rngs.get(uid)
            if rng is None:
                rng = self.rngs[uid] = np.random.default_rng(
                    np.random.SeedSequence([self.seed, 3, zlib.crc32(uid.encode("utf-8"))])
                )
            z = observe(u.x_m, u.y_m, u.heading_rad, u.speed_mps, self.spec.perception, rng)
            tr = self.trackers.get(uid)
            if tr is None:
                self.trackers[uid] = CTRVTracker(z, self.spec.perception, self.spec.tracking)
            else:
                tr.step(z, step_s)
            self.info[uid] = (u.size, u.vclass)
            seen.add(uid)
        for uid in [uid for uid in self.trackers if uid not in seen]:
            del self.trackers[uid]

    def seen(self, users) -> tuple[SeenUser, ...]:
        """Every road user but the designated obstacle, with its track where it has one."""
        out = []
        for u in users:
            if u.vehicle_id == OBSTACLE_ID:
                continue
            tr = self.trackers.get(u.vehicle_id)
            out.append(
                SeenUser(
                    u.vehicle_id,
                    u.vclass,
                    u.pose,
                    u.size,
                    None if tr is None else tr.x.copy(),
                    None if tr is None else tr.P.copy(),
                )
            )
        return tuple(out)

    def relevant(self, ego_xy, ego_speed_mps: float, ego_size, within_s: float) -> list[_LazyTracked]:
        """The tracks that could reach the ego within ``within_s`` (a prefilter on distance and speeds),
        so the risk's cost grows with the road users that matter, not with the network."""
        reach_ego = 0.5 * float(np.hypot(*ego_size))
        out = []
        for uid, tr in self.trackers.items():
            size, vclass = self.info[uid]
            x = tr.x
            gap = float(np.hypot(x[0] - ego_xy[0], x[1] - ego_xy[1])) - reach_ego - 0.5 * float(np.hypot(*size))
            if gap > (max(float(x[3]), 0.0) + ego_speed_mps) * within_s + 1.0:
                continue
            out.append(_LazyTracked(x.copy(), tr.P.copy(), size, self.graph, on_roads=vclass != "pedestrian"))
        return out


NEAR_MISS_M = 1.0
"""A road user whose footprint came within this distance of the ego's without touching it is a near miss [m]."""


class _OtherRoadUsers:
    """The collision judge for every road user other than the designated obstacle (background vehicles,
    cyclists, pedestrians): their footprints against the ego's each step, with a distance prefilter."""

    def __init__(self, ego_size):
        self.ego_size = tuple(ego_size)
        self._reach_m = 0.5 * float(np.hypot(*self.ego_size))
        self.first_contact_step: int | None = None
        self.first_contact_id = ""
        self.first_contact_class = ""
        self.closest: dict[str, tuple[float, str]] = {}
        """Road user id -> (its closest footprint distance to the ego [m], its class)."""

    def observe(self, step: int, ego, users) -> None:
        if ego is None:
            return
        reach = self._reach_m
        for u in users:
            if u.vehicle_id == OBSTACLE_ID:
                continue
            gap = float(np.hypot(u.x_m - ego.x_m, u.y_m - ego.y_m)) - reach - 0.5 * float(np.hypot(*u.size))
            if gap > NEAR_MISS_M:
                continue  # cannot touch, nor come near
            touch, dist = footprint_series(np.asarray([ego.pose]), ego.size, np.asarray([u.pose]), u.size)
            d = float(dist[0])
            if u.vehicle_id not in self.closest or d < self.closest[u.vehicle_id][0]:
                self.closest[u.vehicle_id] = (d, u.vclass)
            if self.first_contact_step is None and bool(touch[0]):
                self.first_contact_step, self.first_contact_id, self.first_contact_class = step, u.vehicle_id, u.vclass

    def near_misses(self, obstacle_distance_m, obstacle_class: str) -> dict[str, int]:
        """Road users (the obstacle included) whose footprint came within :data:`NEAR_MISS_M` of the ego's
        without touching it, by class."""
        out: dict[str, int] = {}
        d_obs = obstacle_distance_m[~np.isnan(obstacle_distance_m)]
        if d_obs.size and 0.0 < d_obs.min() <= NEAR_MISS_M:
            out[obstacle_class] = 1
        for d, cls in self.closest.values():
            if 0.0 < d <= NEAR_MISS_M:
                out[cls] = out.get(cls, 0) + 1
        return out


def _risk_function(ref, state, limits, ego_size, users, licp_spec, prediction):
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


def _ttc_function(ref, state, limits, ego_size, users, ttc_spec, prediction):
    """``ttc(tau_s, plan)``: TTC(t, tau) against the tracked road users at this step, memoised (as
    :func:`_risk_function`); ``users(within_s)`` gives those that could reach the ego within
    ``tau + horizon``."""
    memo = {}

    def ttc(tau_s: float, plan: EgoPlan) -> float:
        key = (round(tau_s / ref.step_s), plan)
        if key not in memo:
            obstacles = [u.get() for u in users(tau_s + ttc_spec.horizon_s)]
            memo[key] = time_to_collision(tau_s, ref, state, plan, limits, ego_size, obstacles, ttc_spec, prediction)
        return memo[key]

    return ttc


def obstacle_speed_profile(scenario: Scenario, start: StartConditions, seed: int, n_steps: int, step_s: float):
    """The obstacle's speeds from insertion on under its scenario's driver model (:mod:`lavqa_sumo.study.obstacle`,
    seeded by the trial); empty for a constant-speed obstacle."""
    o, ot = scenario.spec.obstacle, scenario.obstacle_type
    if o.accel_sd_mps2 == 0 or n_steps <= 0:
        return ()
    v = ou_speed_profile(
        start.obstacle_speed_mps,
        n_steps,
        step_s,
        o.accel_sd_mps2,
        o.accel_time_constant_s,
        obstacle_rng(seed),
        max_speed_mps=scenario.obstacle_speed_limit_mps(),
        accel_mps2=ot.accel_mps2,
        decel_mps2=ot.decel_mps2,
    )
    return tuple(v.tolist())


def trial_setup(
    scenario: Scenario,
    start: StartConditions,
    seed: int,
    with_obstacle: bool = True,
    step_s: float = STEP_S,
    n_steps: int = 0,
) -> TrialSetup:
    """What the simulator is asked to start for a trial (also used to replay a trial's commands);
    ``n_steps``: the trial's length, for the obstacle's speed profile (0: none, it keeps its speed)."""
    et = scenario.ego_type
    obstacles = ()
    if with_obstacle:
        obstacles = (
            VehicleSpawn(
                OBSTACLE_ID,
                scenario.obstacle_type.id,
                scenario.obstacle_edges,
                start.obstacle_depart_time_s,
                start.obstacle_depart_pos_m,
                start.obstacle_speed_mps,
                obstacle_speed_profile(scenario, start, seed, n_steps, step_s),
                depart_lane=scenario.spec.obstacle.depart_lane,
            ),
        )
    setup = TrialSetup(
        network=scenario.network,
        routes=scenario.routes,
        extra_routes=tuple(scenario.traffic_routes),
        additional=tuple(scenario.traffic_additional),
        warmup_s=scenario.spec.traffic.warmup_s,
        seed=seed,
        step_s=step_s,
        ego=VehicleSpawn(
            EGO_ID,
            et.id,
            scenario.ego_edges,
            0.0,
            start.ego_depart_pos_m,
            start.ego_depart_speed_mps,
            depart_lane=scenario.spec.ego.depart_lane,
        ),
        obstacles=obstacles,
        ego_autopilot=False,
        lane_change_duration_s=scenario.spec.maneuver.duration_s,
    )
    return setup


def trial_steps(scenario: Scenario, reference: ReferenceTrajectory, step_s: float) -> int:
    """The most steps a trial runs: its reference's, plus ``trial.extra_time_s``."""
    return reference.n_steps + int(round(scenario.spec.trial.extra_time_s / step_s))


@dataclass(frozen=True, eq=False)
class TrialConfig:
    """What one trial runs: the method, the latency and the trial's identity, and what to record."""

    method: str
    """A registered decision method (:data:`lavqa_sumo.decision.methods.REGISTRY`)."""
    latency_ms: float
    """The decision latency tau [ms]."""
    trial: int
    seed: int
    """The trial's seed (:func:`trial_seed`): start conditions, perception noise and SUMO's ``--seed``."""
    with_obstacle: bool = True
    step_s: float = STEP_S
    track: bool = False
    """Observe and track the obstacle every step (seeded noise, ``scenario.spec.perception``)."""
    risk_taus_s: tuple[float, ...] = ()
    """Also evaluate LICP(t, tau) for each tau [s] every ``risk_every_steps`` steps (implies ``track``)."""
    risk_every_steps: int = 1
    licp_spec: LICPSpec | None = None
    operator: OperatorSpec = OperatorSpec()
    """The remote operator's settings for the operator methods."""
    respond: Callable[[Question, float], str] | None = None
    """Replaces the simulated operator's answer text (``respond(question, perceived_risk)``), for tests."""
    record_others: bool = False
    """Also record every other road user per step (its true footprint and, in sensor range, its track),
    for the figures and the sumo-gui export (implies ``track``)."""
    latency: LatencyModel | None = None
    """Each question's delay drawn from a distribution (None, or ``fixed``: every question waits
    ``latency_ms``); drawn from the trial's latency stream (:data:`LATENCY_STREAM`)."""
    human: Any = None
    """The channel to the person who answers, for the console's ``human_*`` methods."""
    ssm: bool = False
    """Equip the ego with SUMO's SSM device (``TrialSetup.ssm``) and add its ``ssm_*`` columns to the row
    (docs/ssm.md)."""
    on_step: Callable[["StepView"], None] | None = None
    """Called every step, after the world is read and before the method plans (the console's real-time
    pacing and its frames); it must not change anything it is handed."""


class StepView(NamedTuple):
    """What :attr:`TrialConfig.on_step` is handed at step ``k`` (the ego's view of the world)."""

    k: int
    ego: Any
    """The ego's :class:`~lavqa_sumo.sim.boundary.VehicleState` as SUMO has it."""
    state: EgoState
    plan: EgoPlan
    """The plan executed up to this step."""
    scene: Scene
    """The scene the method is handed (``risk(tau_s, plan)``; empty without an operator)."""
    tracks: tuple
    """``(id, mean5, cov5, size)`` of every tracked road user, the designated obstacle first."""
    users: Callable[[float], list] | None
    """``users(within_s)``: the tracked road users (``.get()`` gives their
    :class:`~lavqa_sumo.risk.licp.TrackedObstacle`) that could reach the ego within ``within_s``."""
    reference: ReferenceTrajectory
    """The ego's reference trajectory of this trial."""


def run_trial(simulator: Simulator, scenario: Scenario, config: TrialConfig) -> TrialResult:
    """Run one closed-loop trial and judge it; the estimate and LICP are recorded as ``config`` asks."""
    method, latency_ms, trial, seed = config.method, config.latency_ms, config.trial, config.seed
    with_obstacle, step_s, track = config.with_obstacle, config.step_s, config.track
    risk_taus_s, risk_every_steps, licp_spec = config.risk_taus_s, config.risk_every_steps, config.licp_spec
    operator, respond = config.operator, config.respond
    record_others = config.record_others
    rng = np.random.default_rng(seed)
    start = draw_start_conditions(scenario, rng)
    ref = reference_for(simulator, scenario, start.ego_depart_pos_m, start.ego_depart_speed_mps, step_s)
    start = arrival_start(scenario, ref, start)  # an obstacle timed by its arrival gap
    et = scenario.ego_type
    ot = scenario.obstacle_type
    policy = make_method(
        method,
        latency_s=latency_ms / 1000.0,
        reference=ref,
        rng=rng,
        operator=operator,
        situation=scenario.spec.maneuver.question_situation,
        vehicle=describe_vehicle(ot.vclass, ot.color),
        emergency_decel_mps2=et.emergency_decel_mps2,
        decel_mps2=et.decel_mps2,
        step_s=step_s,
        respond=respond,
        latency=config.latency,
        latency_rng=np.random.default_rng(np.random.SeedSequence([int(seed), LATENCY_STREAM])),
        human=config.human,
    )
    on_step = config.on_step
    limits = Limits(et.accel_mps2, et.decel_mps2, et.emergency_decel_mps2)
    max_steps = ref.n_steps - 1 + int(round(scenario.spec.trial.extra_time_s / step_s))
    setup = trial_setup(scenario, start, seed, with_obstacle, step_s, trial_steps(scenario, ref, step_s))
    if config.ssm:
        setup = replace(setup, ssm=True)
    state = EgoState(float(ref.s_m[0]), float(ref.speed_mps[0]))
    ego_rows: list[tuple] = []
    obs_rows: list[tuple] = []
    sumo_hits: list = []
    commands: list[tuple] = []
    completed_step = None
    nan3 = (np.nan, np.nan, np.nan)
    ego_size = obs_size = None
    track = track or bool(risk_taus_s) or policy.needs_scene or record_others
    risk_taus_s = tuple(float(t) for t in risk_taus_s)
    licp_spec = licp_spec or LICPSpec(step_s=step_s)
    spec = scenario.spec
    # perception noise has its own stream, so tracking never changes a trial's start conditions
    obs_rng = np.random.default_rng(np.random.SeedSequence([int(seed), 1]))
    graph = None
    if risk_taus_s or policy.needs_scene or record_others:
        from lavqa_sumo.sim.network import load_road_graph  # reads the network once per process

        graph = load_road_graph(scenario.network)
    tracker = None
    est_rows, est_cov_rows, licp_rows, other_rows = [], [], [], []
    nan5, nan55, nan_tau = np.full(5, np.nan), np.full((5, 5), np.nan), np.full(len(risk_taus_s), np.nan)
    plan = EgoPlan.CONTINUE
    op_licp = LICPSpec(horizon_steps=max(1, int(round(operator.horizon_s / step_s))), step_s=step_s)
    no_scene = Scene()
    others = _OtherRoadUsers(ego_size=(et.length_m, et.width_m))
    other_tracks = _OtherTracks(seed, spec, graph) if (track and graph is not None) else None
    obstacle_class = scenario.obstacle_type.vclass
    sim = simulator.start(setup)
    try:
        world = sim.world()
        for k in range(max_steps + 1):
            ego = world.ego
            if ego is None:
                raise SimulationError(f"step {k}: the ego is no longer in the simulation")
            ego_rows.append(ego.pose)
            ego_size = ego.size
            obs = next((o for o in world.obstacles if o.vehicle_id == OBSTACLE_ID), None)
            others.observe(k, ego, world.obstacles)
            if obs is not None:
                obs_size = obs.size
            obs_rows.append(obs.pose if obs is not None else nan3)
            if track:
                if obs is None:
                    tracker = None
                else:
                    z = observe(obs.x_m, obs.y_m, obs.heading_rad, obs.speed_mps, spec.perception, obs_rng)
                    if tracker is None:
                        tracker = CTRVTracker(z, spec.perception, spec.tracking)
                    else:
                        tracker.step(z, step_s)
                # the tracker replaces its x and P each step, never writes into them: no copies needed
                est_rows.append(tracker.x if tracker is not None else nan5)
                est_cov_rows.append(tracker.P if tracker is not None else nan55)
                tracked = None
                if tracker is not None and graph is not None and obs is not None:
                    tracked = _LazyTracked(tracker.x, tracker.P, obs.size, graph)
                if other_tracks is not None:
                    other_tracks.update(ego, world.obstacles, step_s)
                    if record_others:
                        other_rows.append(other_tracks.seen(world.obstacles))

                def users(within_s, tracked=tracked, ego=ego, state=state):
                    """The designated obstacle's track and every other that could reach the ego in time."""
                    out = [tracked] if tracked is not None else []
                    if other_tracks is not None:
                        out += other_tracks.relevant((ego.x_m, ego.y_m), state.v_mps, ego.size, within_s)
                    return out

                if risk_taus_s:
                    row = nan_tau  # not evaluated at this step
                    if tracker is None and not (other_tracks and other_tracks.trackers):
                        row = np.zeros(len(risk_taus_s))  # nobody in the network: no risk
                    elif k % risk_every_steps == 0 and (tracked is not None or other_tracks is not None):
                        h_s = licp_spec.horizon_steps * licp_spec.step_s
                        vals = []
                        for tau in risk_taus_s:
                            obstacles = [u.get() for u in users(tau + h_s)]
                            vals.append(
                                latency_induced_collision_probability(
                                    tau, ref, state, plan, limits, ego.size, obstacles, licp_spec, spec.prediction
                                ).value
                                if obstacles
                                else 0.0
                            )
                        row = np.array(vals)
                    licp_rows.append(row)
            sumo_hits.extend(c for c in world.collisions if EGO_ID in (c.collider, c.victim))
            if state.s_m >= ref.end_s_m - 1e-9:
                completed_step = k
                break
            if k == max_steps:
                break
            scene = no_scene
            if policy.needs_scene:
                about = None  # the question is about the designated obstacle, else the closest other user
                if tracked is not None and obs is not None:
                    about, cov = obs.vehicle_id, tracked.cov5
                elif other_tracks is not None and other_tracks.trackers:
                    about = min(
                        other_tracks.trackers,
                        key=lambda u: np.hypot(*(other_tracks.trackers[u].x[:2] - (ego.x_m, ego.y_m))),
                    )
                    cov = other_tracks.trackers[about].P
                if about is not None:
                    a, b, c = cov[0, 0], cov[0, 1], cov[1, 1]
                    sd = float(np.sqrt(0.5 * (a + c) + np.hypot(0.5 * (a - c), b)))  # larger axis of the 2x2
                    risk = _risk_function(ref, state, limits, ego.size, users, op_licp, spec.prediction)
                    ttc = _ttc_function(ref, state, limits, ego.size, users, TTCSpec(step_s=step_s), spec.prediction)
                    scene = Scene((about,), (sd,), risk, ttc)
            if on_step is not None:
                tracks: list[tuple] = []
                if track:
                    if tracker is not None and obs is not None:
                        tracks.append((OBSTACLE_ID, tracker.x, tracker.P, obs.size))
                    if other_tracks is not None:
                        tracks += [(u, t.x, t.P, other_tracks.info[u][0]) for u, t in other_tracks.trackers.items()]
                on_step(StepView(k, ego, state, plan, scene, tuple(tracks), users if track else None, ref))
            plan = policy.plan(k, state, scene)
            state = longitudinal_step(state, plan, ref, limits, step_s)
            x, y, h = ref.pose_at(state.s_m)
            sim.command_ego(PlaceEgo(x, y, h, state.v_mps))
            commands.append((x, y, h, state.v_mps))
            world = sim.step()
    finally:
        sim.close()

    ego_pose = np.asarray(ego_rows, dtype=float)
    obstacle_pose = np.asarray(obs_rows, dtype=float)
    present = ~np.isnan(obstacle_pose[:, 0])
    overlap = np.zeros(len(ego_pose), dtype=bool)
    distance = np.full(len(ego_pose), np.nan)
    if present.any():
        overlap[present], distance[present] = footprint_series(
            ego_pose[present], ego_size, obstacle_pose[present], obs_size
        )
    hit_steps = np.flatnonzero(overlap)
    k_obstacle = int(hit_steps[0]) if hit_steps.size else None
    k_other = others.first_contact_step
    collided = k_obstacle is not None or k_other is not None
    if k_other is not None and (k_obstacle is None or k_other < k_obstacle):
        k_hit, hit_with, hit_class = k_other, others.first_contact_id, others.first_contact_class
    elif k_obstacle is not None:
        k_hit, hit_with, hit_class = k_obstacle, OBSTACLE_ID, obstacle_class
    else:
        k_hit, hit_with, hit_class = None, "", ""
    row = {
        "scenario": scenario.name,
        "method": method,
        "latency_ms": float(latency_ms),
        "trial": int(trial),
        "seed": int(seed),
        "collided": bool(collided),
        "collision_time_s": float(k_hit * step_s) if k_hit is not None else np.nan,
        "collision_with": hit_with,
        "collision_with_class": hit_class,
        "near_misses": json.dumps(others.near_misses(distance, obstacle_class), sort_keys=True),
        "min_distance_m": float(np.nanmin(distance)) if present.any() else np.nan,
        "completed": bool(completed_step is not None and not collided),
        "time_to_complete_s": float(completed_step * step_s) if completed_step is not None and not collided else np.nan,
        "sumo_collision": bool(sumo_hits),
        "sumo_collision_time_s": float(sumo_hits[0].step * step_s) if sumo_hits else np.nan,
        "sumo_collision_type": sumo_hits[0].kind if sumo_hits else "",
        **(sim.ssm().row() if config.ssm else {}),  # SUMO's SSM device on the ego (docs/ssm.md)
        "ego_depart_pos_m": start.ego_depart_pos_m,
        "ego_depart_speed_mps": start.ego_depart_speed_mps,
        "obstacle_depart_time_s": start.obstacle_depart_time_s,
        "obstacle_depart_pos_m": start.obstacle_depart_pos_m,
        "obstacle_speed_mps": start.obstacle_speed_mps,
        # only where the scenario times its obstacle by an arrival gap (other tables keep their columns)
        **({} if start.obstacle_arrival_gap_s is None else {"obstacle_arrival_gap_s": start.obstacle_arrival_gap_s}),
        "reference_duration_s": ref.duration_s,
        "maneuver_start_s": ref.maneuver_start_s,
        "maneuver_end_s": ref.maneuver_end_s,
        "steps": len(ego_pose),
        **policy.record(step_s),
        "error": "",
    }
    result = TrialResult(
        row,
        start,
        ref,
        ego_pose,
        obstacle_pose,
        overlap,
        distance,
        ego_commands=np.asarray(commands, dtype=float).reshape(-1, 4),
    )
    if record_others:
        result.others = other_rows
    if track:
        result.estimate = np.asarray(est_rows)
        result.estimate_cov = np.asarray(est_cov_rows)
    if risk_taus_s:
        result.risk_taus_s = risk_taus_s
        result.licp = np.asarray(licp_rows).reshape(len(ego_pose), len(risk_taus_s))
    return result


def replay_commands(
    simulator: Simulator,
    scenario: Scenario,
    result: TrialResult,
    seed: int,
    with_obstacle: bool = True,
    step_s: float = STEP_S,
) -> int:
    """Bare SUMO: the same trial's ego commands replayed, stepping and reading the world, nothing else.

    The cost floor of a trial (what any method pays for the simulator itself); returns the steps run.
    """
    commands = result.ego_commands
    if commands is None:
        raise ValueError("the result holds no ego commands to replay")
    sim = simulator.start(
        trial_setup(
            scenario, result.start, seed, with_obstacle, step_s, trial_steps(scenario, result.reference, step_s)
        )
    )
    try:
        sim.world()
        for x, y, h, v in commands:
            sim.command_ego(PlaceEgo(float(x), float(y), float(h), float(v)))
            sim.step()
    finally:
        sim.close()
    return len(commands)

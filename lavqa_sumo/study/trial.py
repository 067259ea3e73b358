"""One closed-loop trial: the ego follows its reference under a method's plans while SUMO steps.

The loop is plain Python over the :mod:`lavqa_sumo.sim.boundary` boundary, with integer step indices:

1. draw the start conditions from the trial's ``numpy.random.Generator``;
2. fetch (or record) the ego's reference trajectory for its start condition;
3. each step, the stages of :mod:`lavqa_sumo.study.stages`: sense the world (the ego, the designated
   obstacle, every road user, their noisy observations), judge contacts on the true footprints, track
   (the EKFs), assess (LICP for the recorded series; the method's :class:`~lavqa_sumo.decision.methods.Scene`
   with LICP and TTC on demand), record, decide (the method and its remote operator) and act (the
   longitudinal controller and the ego's command), then step the simulator;
4. judge the designated obstacle on the whole series of true footprints (oriented rectangles from
   SUMO's poses and the vehicle types' sizes), beside SUMO's own collision reports.

A trial ends when the ego reaches the end of its reference path, or at the time limit (the reference's
duration plus ``trial.extra_time_s``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, NamedTuple

import numpy as np

from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.methods import OperatorSpec, Scene
from lavqa_sumo.decision.vqa import Question
from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.licp import LICPSpec
from lavqa_sumo.scenario.load import Scenario, StartConditions, draw_start_conditions
from lavqa_sumo.sim.boundary import EGO_ID, STEP_S, PlaceEgo, Simulator, TrialSetup, VehicleSpawn
from lavqa_sumo.study.arrival import arrival_start
from lavqa_sumo.study.obstacle import obstacle_rng, ou_speed_profile, ramp_speed_profile
from lavqa_sumo.study.reference import reference_for, turn_lane_speeds
from lavqa_sumo.study.stages.act import Act
from lavqa_sumo.study.stages.assess import NO_SCENE, Assess
from lavqa_sumo.study.stages.assess import risk_function as _risk_function
from lavqa_sumo.study.stages.assess import ttc_function as _ttc_function
from lavqa_sumo.study.stages.decide import Decide
from lavqa_sumo.study.stages.judge import NEAR_MISS_M, Judge
from lavqa_sumo.study.stages.record import Record, TrialResult
from lavqa_sumo.study.stages.sense import OBSTACLE_ID, Sense, Sensed
from lavqa_sumo.study.stages.track import SeenUser, Track, Tracks

__all__ = [
    "TrialConfig",
    "TrialResult",
    "run_trial",
    "replay_commands",
    "trial_setup",
    "trial_seed",
    "OBSTACLE_ID",
    "NEAR_MISS_M",
    "SeenUser",
    "StepView",
    "STEP_S",
    "_risk_function",
    "_ttc_function",
]


def trial_seed(base_seed: int, scenario_name: str, trial: int) -> int:
    """The seed of trial ``trial`` of a scenario: the same for every method and latency (paired trials).

    Derived with ``numpy.random.SeedSequence`` from the sweep's seed, the scenario's name and the trial
    index; a 31-bit integer, so it is also a valid SUMO ``--seed``.
    """
    name_key = [b for b in scenario_name.encode("utf-8")]
    ss = np.random.SeedSequence([int(base_seed), int(trial), len(name_key), *name_key])
    return int(ss.generate_state(1, dtype=np.uint32)[0] >> 1)


def obstacle_speed_profile(scenario: Scenario, start: StartConditions, seed: int, n_steps: int, step_s: float):
    """The obstacle's speeds from insertion on under its scenario's driver model (:mod:`lavqa_sumo.study.obstacle`,
    seeded by the trial); empty for a constant-speed obstacle."""
    o, ot = scenario.spec.obstacle, scenario.obstacle_type
    if o.accel_mps2 > 0 and n_steps > 0:  # scripted: a constant acceleration up to the speed limit
        top = scenario.obstacle_speed_limit_mps()
        ramp = ramp_speed_profile(start.obstacle_speed_mps, n_steps, step_s, o.accel_mps2, top)
        return tuple(ramp.tolist())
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
    warmup_cache: Path | None = None,
) -> TrialSetup:
    """What the simulator is asked to start for a trial (also used to replay a trial's commands);
    ``n_steps``: the trial's length, for the obstacle's speed profile (0: none, it keeps its speed);
    ``warmup_cache``: a folder of saved warm-up states (``TrialSetup.warmup_cache``)."""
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
                sumo_driven=scenario.spec.obstacle.sumo_driven,
            ),
        )
    setup = TrialSetup(
        network=scenario.network,
        routes=scenario.routes,
        extra_routes=tuple(scenario.traffic_routes),
        additional=tuple(scenario.traffic_additional),
        warmup_s=scenario.spec.traffic.warmup_s,
        warmup_cache=warmup_cache,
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
        lane_speeds_mps=turn_lane_speeds(scenario),  # as the reference was recorded (the other users meet them)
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
    warmup_cache: Path | None = None
    """A folder of saved warm-up states (``TrialSetup.warmup_cache``): the scenario's warm-up is stepped
    once per seed and later runs of the seed start from its state (when SUMO's state is exact); None:
    every run steps it."""
    prune_licp: bool = False
    """The operator's LICP by branch and bound over the horizon's steps (``LICPSpec.prune_steps``): the
    same values, bit for bit; faster or slower by the horizon (``python -m lavqa_sumo.bench``)."""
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
    """Run one closed-loop trial and judge it; the estimate and LICP are recorded as ``config`` asks.

    The stages (:mod:`lavqa_sumo.study.stages`) are built from ``config``; each step senses, judges,
    tracks, assesses, records, then (unless the trial has ended) decides and acts, and SUMO steps.
    """
    step_s, spec = config.step_s, scenario.spec
    rng = np.random.default_rng(config.seed)
    start = draw_start_conditions(scenario, rng)
    ref = reference_for(
        simulator, scenario, start.ego_depart_pos_m, start.ego_depart_speed_mps, step_s, config.warmup_cache
    )
    start = arrival_start(scenario, ref, start)  # an obstacle timed by its arrival gap
    decide = Decide.build(config, scenario, ref, rng)
    et = scenario.ego_type
    limits = Limits(et.accel_mps2, et.decel_mps2, et.emergency_decel_mps2)
    taus_s = tuple(float(t) for t in config.risk_taus_s)
    track = config.track or bool(taus_s) or decide.needs_scene or config.record_others
    graph = None
    if taus_s or decide.needs_scene or config.record_others:
        from lavqa_sumo.sim.network import load_road_graph  # reads the network once per process

        graph = load_road_graph(scenario.network)
    sense = Sense(config.seed, spec.perception, observe_obstacle=track, observe_others=track and graph is not None)
    tracker = Track(spec, graph, others=sense.observe_others, step_s=step_s) if track else None
    op_steps = max(1, int(round(config.operator.horizon_s / step_s)))
    op_licp = LICPSpec(horizon_steps=op_steps, step_s=step_s, prune_steps=config.prune_licp)
    licp_spec = config.licp_spec or LICPSpec(step_s=step_s)
    assess = Assess(
        ref,
        limits,
        spec.prediction,
        taus_s,
        config.risk_every_steps,
        licp_spec,
        op_licp,
        step_s,
        decide.stale_view_steps,
        decide.stale_ahead_steps,
    )
    judge = Judge((et.length_m, et.width_m), scenario.obstacle_type.vclass)
    record = Record(track, taus_s, config.record_others)
    max_steps = ref.n_steps - 1 + int(round(spec.trial.extra_time_s / step_s))
    n_steps = trial_steps(scenario, ref, step_s)
    setup = trial_setup(scenario, start, config.seed, config.with_obstacle, step_s, n_steps, config.warmup_cache)
    sim = simulator.start(replace(setup, ssm=True) if config.ssm else setup)
    act = Act(sim, ref, limits, step_s)
    state, plan = EgoState(float(ref.s_m[0]), float(ref.speed_mps[0])), EgoPlan.CONTINUE
    completed_step, tracks = None, None
    try:
        world = sim.world()
        for k in range(max_steps + 1):
            seen = sense.step(k, world)
            judge.step(seen)
            if tracker is not None:
                tracks = tracker.step(seen)
            record.step(seen, tracks, assess.series(seen, tracks, state, plan) if taus_s else None)
            if state.s_m >= ref.end_s_m - 1e-9:
                completed_step = k
                break
            if k == max_steps:
                break
            scene = assess.scene(seen, tracks, state) if decide.needs_scene else NO_SCENE
            if config.on_step is not None:
                config.on_step(_step_view(seen, state, plan, scene, tracks, ref))
            plan = decide.step(k, state, scene)
            state = act.step(state, plan)
            world = sim.step()
    finally:
        sim.close()
    ego_pose, obstacle_pose = record.poses()
    overlap, distance, judged = judge.verdict(ego_pose, record.ego_size, obstacle_pose, record.obstacle_size, step_s)
    ssm = sim.ssm().row() if config.ssm else {}  # SUMO's SSM device on the ego (docs/ssm.md)
    row = _trial_row(scenario, config, start, ref, judged, completed_step, ssm, decide.record(step_s), len(ego_pose))
    result = record.result(row, start, ref, ego_pose, obstacle_pose, overlap, distance, act.commands)
    result.answer_timings = decide.timings()
    return result


def _trial_row(scenario, config, start, ref, judged, completed_step, ssm, method_columns, steps) -> dict:
    """The trial's line of ``trials.csv``: its identity, the judge's columns, completion, SUMO's SSM
    columns, the start conditions, the reference's timing and the method's columns."""
    step_s = config.step_s
    completed = completed_step is not None and not judged["collided"]
    return {
        "scenario": scenario.name,
        "method": config.method,
        "latency_ms": float(config.latency_ms),
        "trial": int(config.trial),
        "seed": int(config.seed),
        **{c: judged[c] for c in JUDGED[:6]},
        "completed": completed,
        "time_to_complete_s": float(completed_step * step_s) if completed_step is not None and completed else np.nan,
        **{c: judged[c] for c in JUDGED[6:]},
        **ssm,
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
        "steps": steps,
        **method_columns,
        "error": "",
    }


JUDGED = (
    "collided",
    "collision_time_s",
    "collision_with",
    "collision_with_class",
    "near_misses",
    "min_distance_m",
    "sumo_collision",
    "sumo_collision_time_s",
    "sumo_collision_type",
)
"""The judge's columns of a trial's row, in the order of ``trials.csv`` (completion comes between the
sixth and the seventh)."""


def _step_view(seen: Sensed, state, plan, scene, tracks: Tracks | None, ref) -> "StepView":
    """What :attr:`TrialConfig.on_step` is handed."""
    if tracks is None:
        return StepView(seen.k, seen.ego, state, plan, scene, (), None, ref)
    listing = tracks.listing(seen.obstacle.size if seen.obstacle is not None else None)
    return StepView(seen.k, seen.ego, state, plan, scene, listing, tracks.users(seen.ego, state.v_mps), ref)


def replay_commands(
    simulator: Simulator,
    scenario: Scenario,
    result: TrialResult,
    seed: int,
    with_obstacle: bool = True,
    step_s: float = STEP_S,
    loop_s: list[float] | None = None,
) -> int:
    """Bare SUMO: the same trial's ego commands replayed, stepping and reading the world, nothing else.

    The cost floor of a trial (what any method pays for the simulator itself); returns the steps run.
    ``loop_s``: the stepping loop's seconds (without the start and the close) are appended to it.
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
        rows = np.asarray(commands, dtype=float).tolist()  # Python floats, as the loop's commands are
        t0 = time.perf_counter()
        for x, y, h, v in rows:
            sim.command_ego(PlaceEgo(x, y, h, v))
            sim.step()
        if loop_s is not None:
            loop_s.append(time.perf_counter() - t0)
    finally:
        sim.close()
    return len(commands)

"""The stages of a trial's step (lavqa_sumo.study.stages), each on its own: sense, judge, track, assess,
record, decide, act. SUMO-free: hand-made worlds; the loop on real SUMO is tested in test_sumo_*.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fakes import fake_scenario

from lavqa_sumo.decision.methods import MethodInfo, Proceed, Scene
from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits, longitudinal_step
from lavqa_sumo.ego.reference import ReferenceTrajectory
from lavqa_sumo.risk.ekf import CTRVTracker
from lavqa_sumo.risk.licp import LICPSpec, latency_induced_collision_probability
from lavqa_sumo.risk.prediction import PredictionSpec
from lavqa_sumo.risk.tracking import PerceptionSpec, TrackingSpec, observe
from lavqa_sumo.sim.boundary import EGO_ID, PlaceEgo, SimulationError, SumoCollision, VehicleState, World
from lavqa_sumo.study.stages import OBSTACLE_ID, Act, Assess, Decide, Judge, Record, Sense, Track
from lavqa_sumo.study.stages.assess import NO_SCENE
from lavqa_sumo.study.stages.judge import NEAR_MISS_M

DT = 0.01
LIMITS = Limits(3.0, 4.5, 9.0)


def car(uid, x, y=0.0, heading=0.0, speed=10.0, vclass="passenger", size=(4.6, 1.9)):
    return VehicleState(uid, float(x), float(y), heading, speed, size[0], size[1], "E", 0.0, 0.0, vclass)


def world(k, ego, *users, collisions=()):
    return World(k, ego, tuple(users), tuple(collisions))


class _Spec:
    """The two fields of a scenario spec the tracker reads."""

    def __init__(self, range_m=math.inf):
        self.perception = PerceptionSpec(range_m=range_m)
        self.tracking = TrackingSpec()


class _NoRoads:
    """A road graph that matches nothing: tracks are predicted without paths."""

    def match(self, *pose):
        return None

    def paths(self, lane):
        return ()


def straight_reference(speed=10.0, steps=1500):
    s = np.arange(steps) * speed * DT
    pose = np.column_stack([s, np.zeros(steps), np.zeros(steps)])
    return ReferenceTrajectory(DT, pose, np.full(steps, speed), s, 500, 700)


# --- sense ---------------------------------------------------------------------------------------------------


def test_sense_picks_the_obstacle_and_draws_its_observation_from_its_own_stream():
    spec = PerceptionSpec()
    sense = Sense(7, spec, observe_obstacle=True, observe_others=False)
    ego, obs, other = car(EGO_ID, 0), car(OBSTACLE_ID, 30, 3.0, 1.0, 8.0), car("bg", 10)
    seen = sense.step(0, world(0, ego, other, obs))
    assert seen.ego is ego and seen.obstacle is obs and seen.users == (other, obs) and seen.z_others == ()
    rng = np.random.default_rng(np.random.SeedSequence([7, 1]))
    assert np.array_equal(seen.z_obstacle, observe(30.0, 3.0, 1.0, 8.0, spec, rng))
    # not observing: the world is read, nothing drawn
    quiet = Sense(7, spec, observe_obstacle=False, observe_others=False).step(0, world(0, ego, obs))
    assert quiet.obstacle is obs and quiet.z_obstacle is None


def test_sense_observes_the_others_in_range_on_streams_independent_of_the_obstacle():
    spec = PerceptionSpec(range_m=50.0)
    ego, near, far = car(EGO_ID, 0), car("near", 40), car("far", 60)
    with_obs = Sense(3, spec, True, True).step(0, world(0, ego, near, far, car(OBSTACLE_ID, 20)))
    without = Sense(3, spec, True, True).step(0, world(0, ego, near, far))
    assert [u.vehicle_id for u, _ in with_obs.z_others] == ["near"]
    assert np.array_equal(with_obs.z_others[0][1], without.z_others[0][1])
    assert without.obstacle is None and without.z_obstacle is None


def test_sense_keeps_the_ego_s_collisions_and_fails_once_the_ego_is_gone():
    sense = Sense(1, PerceptionSpec(), False, False)
    mine = SumoCollision(3, EGO_ID, "bg", "collision", "E_0")
    theirs = SumoCollision(3, "a", "b", "collision", "E_0")
    assert sense.step(3, world(3, car(EGO_ID, 0), collisions=(theirs, mine))).collisions == (mine,)
    with pytest.raises(SimulationError, match="step 4: the ego is no longer"):
        sense.step(4, world(4, None))


# --- track ---------------------------------------------------------------------------------------------------


def test_track_follows_the_obstacle_as_an_ekf_fed_the_same_observations():
    spec = _Spec()
    sense, track = Sense(5, spec.perception, True, False), Track(spec, _NoRoads(), others=False, step_s=DT)
    ref_tracker, zs = None, []
    for k in range(20):
        seen = sense.step(k, world(k, car(EGO_ID, k * 0.1), car(OBSTACLE_ID, 50 - k * 0.1, speed=10.0)))
        tracks = track.step(seen)
        zs.append(seen.z_obstacle)
        if ref_tracker is None:
            ref_tracker = CTRVTracker(zs[0], spec.perception, spec.tracking)
        else:
            ref_tracker.step(zs[-1], DT)
        assert np.array_equal(tracks.mean5, ref_tracker.x) and np.array_equal(tracks.cov5, ref_tracker.P)
    assert tracks.obstacle is not None and tracks.obstacle.get().paths == ()
    # it leaves the network: the track is retired; it comes back: a new track
    gone = track.step(sense.step(20, world(20, car(EGO_ID, 2.0))))
    assert gone.mean5 is None and gone.obstacle is None and not gone.any
    back = track.step(sense.step(21, world(21, car(EGO_ID, 2.1), car(OBSTACLE_ID, 40))))
    assert np.allclose(back.cov5, CTRVTracker(np.zeros(4), spec.perception, spec.tracking).P)


def test_track_starts_and_retires_the_others_with_the_sensor_range_and_hands_on_those_that_can_reach():
    spec = _Spec(range_m=100.0)
    sense, track = Sense(2, spec.perception, True, True), Track(spec, _NoRoads(), others=True, step_s=DT)
    ego = car(EGO_ID, 0, speed=10.0)
    tracks = track.step(sense.step(0, world(0, ego, car("close", 20, speed=0.0), car("ahead", 90, speed=0.0))))
    assert set(tracks.others.trackers) == {"close", "ahead"} and tracks.mean5 is None and tracks.any
    assert tracks.listing(None)[0][0] == "close" and len(tracks.listing(None)) == 2
    users = tracks.users(ego, 10.0)
    # within 1 s at 10 m/s the ego reaches the car 20 m ahead's rear only with the prefilter's margin: the
    # standing car 90 m ahead cannot be reached, the one 20 m ahead can within 2 s
    assert [u.mean5[0] for u in users(2.0)] == pytest.approx([20.0], abs=2.0)
    assert len(users(10.0)) == 2
    tracks = track.step(sense.step(1, world(1, ego, car("close", 20, speed=0.0), car("ahead", 190, speed=0.0))))
    assert set(tracks.others.trackers) == {"close"}


# --- assess --------------------------------------------------------------------------------------------------


def _assess(taus=(0.0, 0.3), every=2):
    ref = straight_reference()
    spec = LICPSpec(step_s=DT)
    return ref, spec, Assess(ref, LIMITS, PredictionSpec(), taus, every, spec, LICPSpec(horizon_steps=40), DT)


def _oncoming_tracks(k=0, x=18.0):
    spec = _Spec()
    sense, track = Sense(9, spec.perception, True, False), Track(spec, _NoRoads(), others=False, step_s=DT)
    ego = car(EGO_ID, 0.0)
    seen = sense.step(k, world(k, ego, car(OBSTACLE_ID, x, 0.0, math.pi, 10.0)))
    return seen, track.step(seen)


def test_assess_series_is_licp_at_each_tau_on_its_steps_and_zero_with_nobody():
    ref, spec, assess = _assess()
    state = EgoState(0.0, 10.0)
    seen, tracks = _oncoming_tracks(k=0)
    values = assess.series(seen, tracks, state, EgoPlan.CONTINUE)
    expected = [
        latency_induced_collision_probability(
            tau, ref, state, EgoPlan.CONTINUE, LIMITS, seen.ego.size, [tracks.obstacle.get()], spec, PredictionSpec()
        ).value
        for tau in (0.0, 0.3)
    ]
    assert values.tolist() == expected and expected[1] > expected[0]
    odd, odd_tracks = _oncoming_tracks(k=1)
    assert np.isnan(assess.series(odd, odd_tracks, state, EgoPlan.CONTINUE)).all()
    alone = Sense(9, PerceptionSpec(), True, False).step(1, world(1, car(EGO_ID, 0.0)))
    assert assess.series(alone, None, state, EgoPlan.CONTINUE).tolist() == [0.0, 0.0]


def test_assess_scene_is_about_the_obstacle_with_its_larger_position_sd_and_risk_on_demand(monkeypatch):
    ref, _, assess = _assess()
    seen, tracks = _oncoming_tracks()
    state = EgoState(0.0, 10.0)
    assert assess.scene(seen, None, state) is NO_SCENE
    scene = assess.scene(seen, tracks, state)
    assert scene.obstacle_ids == (OBSTACLE_ID,)
    assert scene.position_sd_m[0] == pytest.approx(math.sqrt(np.linalg.eigvalsh(tracks.cov5[:2, :2]).max()))
    calls = []
    import lavqa_sumo.study.stages.assess as assess_module

    real = assess_module.latency_induced_collision_probability
    monkeypatch.setattr(
        assess_module, "latency_induced_collision_probability", lambda *a: calls.append(a[0]) or real(*a)
    )
    first = scene.risk(0.3, EgoPlan.CONTINUE)
    assert scene.risk(0.3, EgoPlan.CONTINUE) == first and calls == [0.3]  # evaluated once, when asked
    assert scene.risk(0.3, EgoPlan.brake_now(4.5)) < first and len(calls) == 2
    assert scene.ttc(0.0, EgoPlan.CONTINUE) == pytest.approx((18.0 - 4.6) / 20.0, abs=0.1)


# --- judge ---------------------------------------------------------------------------------------------------


def test_judge_finds_the_first_contact_with_another_road_user_and_the_obstacle_s_near_miss():
    judge = Judge((4.6, 1.9), "passenger")
    ego_xs = np.arange(10) * 1.0
    for k, x in enumerate(ego_xs):
        # a standing car whose rear is at 12.3 m: the ego's front (x + 2.3) touches it from x = 10... never
        # here; a bicycle crossing at x = 7 touches at step 7
        bike = car("bike", 7.0, 5.0 - k * 0.7, -math.pi / 2, 0.0, "bicycle", (1.6, 0.65))
        judge.step(Sense(0, PerceptionSpec(), False, False).step(k, world(k, car(EGO_ID, x), bike)))
    ego_pose = np.column_stack([ego_xs, np.zeros(10), np.zeros(10)])
    # the obstacle runs parallel, 0.5 m beside the ego's footprint: a near miss, never a contact
    obstacle_pose = np.column_stack([ego_xs, np.full(10, 1.9 + 0.5), np.zeros(10)])
    obstacle_pose[:2] = np.nan  # not yet in the network
    overlap, distance, cols = judge.verdict(ego_pose, (4.6, 1.9), obstacle_pose, (4.6, 1.9), DT)
    assert not overlap.any() and np.isnan(distance[:2]).all() and distance[2:] == pytest.approx(0.5)
    assert cols["collided"] and cols["collision_with"] == "bike" and cols["collision_with_class"] == "bicycle"
    k_touch = judge.others.first_contact_step
    assert cols["collision_time_s"] == pytest.approx(k_touch * DT) and 4 <= k_touch <= 8
    assert cols["near_misses"] == '{"passenger": 1}' and 0.5 <= NEAR_MISS_M
    assert cols["min_distance_m"] == pytest.approx(0.5) and not cols["sumo_collision"]


def test_judge_takes_the_obstacle_when_it_is_touched_first_and_keeps_sumo_s_reports():
    judge = Judge((4.6, 1.9), "passenger")
    report = SumoCollision(2, EGO_ID, OBSTACLE_ID, "collision", "E_0")
    for k in range(4):
        judge.step(Sense(0, PerceptionSpec(), False, False).step(k, world(k, car(EGO_ID, k), collisions=[report])))
    ego_pose = np.column_stack([np.arange(4.0), np.zeros(4), np.zeros(4)])
    obstacle_pose = np.column_stack([np.full(4, 7.0), np.zeros(4), np.zeros(4)])  # touched from x = 2.4 on
    overlap, _, cols = judge.verdict(ego_pose, (4.6, 1.9), obstacle_pose, (4.6, 1.9), DT)
    assert overlap.tolist() == [False, False, False, True]
    assert cols["collided"] and cols["collision_with"] == OBSTACLE_ID and cols["collision_time_s"] == 3 * DT
    assert cols["sumo_collision"] and cols["sumo_collision_time_s"] == 2 * DT and len(judge.sumo_hits) == 4


# --- record --------------------------------------------------------------------------------------------------


def test_record_keeps_the_series_with_nan_while_the_obstacle_is_absent():
    spec = _Spec()
    sense, track = Sense(4, spec.perception, True, True), Track(spec, _NoRoads(), others=True, step_s=DT)
    record = Record(track=True, risk_taus_s=(0.2,), others=True)
    for k in range(3):
        users = (car(OBSTACLE_ID, 30 - k), car("bg", 10)) if k else (car("bg", 10),)
        seen = sense.step(k, world(k, car(EGO_ID, k * 0.1), *users))
        record.step(seen, track.step(seen), np.array([0.1 * k]))
    ego_pose, obstacle_pose = record.poses()
    assert ego_pose[:, 0].tolist() == [0.0, 0.1, 0.2] and np.isnan(obstacle_pose[0]).all()
    assert obstacle_pose[1:, 0].tolist() == [29.0, 28.0] and record.obstacle_size == (4.6, 1.9)
    res = record.result({"a": 1}, None, None, ego_pose, obstacle_pose, np.zeros(3, bool), np.zeros(3), [(0, 0, 0, 1)])
    assert np.isnan(res.estimate[0]).all() and not np.isnan(res.estimate[1:]).any()
    assert res.estimate_cov.shape == (3, 5, 5) and res.licp.shape == (3, 1) and res.risk_taus_s == (0.2,)
    assert [tuple(u.user_id for u in step) for step in res.others] == [("bg",)] * 3
    assert res.others[0][0].estimate is not None and res.ego_commands.shape == (1, 4)
    bare = Record(False, (), False).result({}, None, None, ego_pose, obstacle_pose, None, None, [])
    assert bare.estimate is None and bare.licp is None and bare.others is None
    with pytest.raises(ValueError, match="did not record licp"):
        bare.series("licp")


# --- decide --------------------------------------------------------------------------------------------------


class _Always:
    name, needs_scene = "always", True

    def __init__(self, plan):
        self.plan_, self.seen = plan, []

    def plan(self, step, ego_state, scene):
        self.seen.append((step, scene))
        return self.plan_

    def record(self, step_s):
        return {"questions": len(self.seen)}


def test_decide_runs_a_registered_method_built_for_the_trial(monkeypatch):
    from lavqa_sumo.decision import methods
    from lavqa_sumo.study.trial import TrialConfig

    made = []
    monkeypatch.setitem(
        methods.REGISTRY,
        "always_brake",
        MethodInfo("always_brake", "brakes", lambda ctx: made.append(ctx) or _Always(EgoPlan.brake_now(4.5))),
    )
    sc = fake_scenario()
    ref = straight_reference()
    decide = Decide.build(TrialConfig("always_brake", 250.0, 0, 11), sc, ref, np.random.default_rng(0))
    assert decide.needs_scene and made[0].latency_s == 0.25 and made[0].reference is ref
    assert made[0].vehicle == "red car" and made[0].decel_mps2 == sc.ego_type.decel_mps2
    scene = Scene(("x",), (0.5,))
    assert decide.step(3, EgoState(0.0, 10.0), scene) == EgoPlan.brake_now(4.5)
    assert decide.policy.seen == [(3, scene)] and decide.record(DT) == {"questions": 1}
    assert not Decide(Proceed()).needs_scene


# --- act -----------------------------------------------------------------------------------------------------


class _Commands:
    def __init__(self):
        self.got = []

    def command_ego(self, command):
        self.got.append(command)


def test_act_steps_the_controller_and_commands_the_reference_pose():
    ref, sim = straight_reference(), _Commands()
    act = Act(sim, ref, LIMITS, DT)
    state = EgoState(5.0, 10.0)
    for _ in range(3):
        expected = longitudinal_step(state, EgoPlan.brake_now(4.5), ref, LIMITS, DT)
        state = act.step(state, EgoPlan.brake_now(4.5))
        assert state == expected
    assert sim.got[-1] == PlaceEgo(*ref.pose_at(state.s_m), state.v_mps) and len(act.commands) == 3
    assert act.commands[-1] == tuple(sim.got[-1])
    # a controller of one's own plugs in
    creep = Act(_Commands(), ref, LIMITS, DT, controller=lambda st, plan, r, lim, dt: EgoState(st.s_m + 0.01, 1.0))
    assert creep.step(EgoState(5.0, 10.0), EgoPlan.CONTINUE) == EgoState(5.01, 1.0)


# --- the loop ------------------------------------------------------------------------------------------------


def test_run_trial_s_loop_body_stays_one_screen_of_stage_calls():
    import ast
    import inspect

    from lavqa_sumo.study import trial

    tree = ast.parse(inspect.getsource(trial.run_trial))
    (loop,) = [n for n in ast.walk(tree) if isinstance(n, ast.For)]
    assert loop.end_lineno - loop.lineno + 1 <= 60
    calls = [n.func for n in ast.walk(loop) if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)]
    called = {f.value.id for f in calls if isinstance(f.value, ast.Name)}
    assert {"sense", "judge", "tracker", "assess", "record", "decide", "act", "sim"} <= called


def test_assess_scene_makes_its_sd_and_functions_when_first_read_and_the_same_as_at_once(monkeypatch):
    """The scene of a step is lazy (issue 26): nothing but the road user's id is made until a method reads
    more, and what it reads is what the eager scene held (the sd by the same formula, the risk of the same step)."""
    import lavqa_sumo.study.stages.assess as assess_module

    ref, _, assess = _assess()
    seen, tracks = _oncoming_tracks()
    state = EgoState(0.0, 10.0)
    made = []
    real = assess_module.Assess._functions
    monkeypatch.setattr(assess_module.Assess, "_functions", lambda self, *a: made.append(1) or real(self, *a))
    scene = assess.scene(seen, tracks, state)
    assert isinstance(scene, assess_module.Scene) and scene.obstacle_ids == (OBSTACLE_ID,) and made == []
    a, b, c = tracks.cov5[0, 0], tracks.cov5[0, 1], tracks.cov5[1, 1]
    assert scene.position_sd_m == (float(np.sqrt(0.5 * (a + c) + np.hypot(0.5 * (a - c), b))),) and made == []
    eager = assess_module.risk_function(
        ref, state, LIMITS, seen.ego.size, tracks.users(seen.ego, state.v_mps), assess.operator_licp, PredictionSpec()
    )
    assert scene.risk(0.3, EgoPlan.CONTINUE) == eager(0.3, EgoPlan.CONTINUE) and made == [1]
    scene.ttc(0.0, EgoPlan.CONTINUE), scene.stale_risk(0, EgoPlan.CONTINUE)
    assert made == [1]  # made once for all three


def test_the_stale_view_remembers_tracks_unmatched_and_matches_them_when_asked():
    """The baseline's stale view keeps each step's tracks and map-matches only those a question looks back
    to (issue 26): the same LICP as matching every step."""
    ref = straight_reference()
    assess = Assess(ref, LIMITS, PredictionSpec(), (), 1, LICPSpec(step_s=DT), LICPSpec(horizon_steps=40), DT, 3)
    state = EgoState(0.0, 10.0)
    scenes, seens = [], []
    for k in range(5):
        seen, tracks = _oncoming_tracks(k=k, x=8.0 - 0.1 * k)
        scenes.append(assess.scene(seen, tracks, state))
        seens.append((seen, tracks))
    assert all(u._tracked is None for step in assess._past for u in step)  # nothing matched yet
    seen3, tracks3 = seens[-4]
    expected = latency_induced_collision_probability(
        0.0, ref, state, EgoPlan.CONTINUE, LIMITS, seen3.ego.size, [tracks3.obstacle.get()],
        assess.operator_licp, PredictionSpec(),
    ).value  # fmt: skip
    assert scenes[-1].stale_risk(3, EgoPlan.CONTINUE) == expected > 0

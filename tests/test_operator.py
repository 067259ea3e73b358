"""The question loop and the simulated operator (pure: a synthetic reference and scene, no simulator)."""

import dataclasses
import json
import math

import numpy as np
import pytest

from lavqa_sumo.decision.methods import REGISTRY, OperatorSpec, Scene, empty_record, make_method, method_names, register
from lavqa_sumo.decision.operator import RemoteOperator
from lavqa_sumo.ego.control import EgoPlan, EgoState, Limits, longitudinal_step
from lavqa_sumo.ego.reference import ReferenceTrajectory

DT = 0.01
LIMITS = Limits(3.0, 4.5, 9.0)
CADENCE = OperatorSpec(trigger="cadence", yield_mode="brake", yield_decel="decel", baseline_view="fresh", horizon_s=0.4)
"""Questions at a cadence, a brake along the path at the type's decel, the baseline judging the scene now:
the variants (the first version's defaults) the tests of the cadence below exercise."""
VARIANT = dataclasses.replace(CADENCE, trigger="rising_risk", yield_mode="stop_line")
"""The rising-risk trigger and the stop-line yield: the variants most tests below exercise."""


def straight_reference(speed=10.0, steps=1200, start=500, end=700):
    s = np.arange(steps) * speed * DT
    pose = np.column_stack([s, np.zeros(steps), np.zeros(steps)])
    return ReferenceTrajectory(DT, pose, np.full(steps, speed), s, start, end)


class RiskScript:
    """A scene whose risk is a function of the step; remembers which latencies were asked for."""

    def __init__(self, fn, obstacle="obstacle", sd=0.3):
        self.fn, self.obstacle, self.sd = fn, obstacle, sd
        self.asked = []
        self.step = 0

    def scene(self, step):
        self.step = step

        def risk(tau_s, plan):
            self.asked.append((step, round(tau_s, 6), plan))
            return self.fn(step, tau_s)

        return Scene((self.obstacle,), (self.sd,), risk)


def drive(op, ref, script, steps, start_step=0):
    """Run ``op`` over ``steps`` steps of the longitudinal loop; returns the plans and states."""
    state = EgoState(float(ref.s_m[start_step]), float(ref.speed_mps[start_step]))
    plans, states = [], []
    for k in range(start_step, start_step + steps):
        plan = op.plan(k, state, script.scene(k))
        plans.append(plan)
        states.append(state)
        state = longitudinal_step(state, plan, ref, LIMITS, DT)
    return plans, states


def operator(name="lavqa", latency_s=0.3, spec=VARIANT, ref=None, respond=None):
    ref = ref or straight_reference()
    return make_method(
        name,
        latency_s=latency_s,
        reference=ref,
        operator=spec,
        situation="right_turn",
        vehicle="red car",
        emergency_decel_mps2=LIMITS.emergency_decel_mps2,
        decel_mps2=LIMITS.decel_mps2,
        step_s=DT,
        respond=respond,
    ), ref


def test_the_answer_takes_effect_exactly_tau_after_the_question():
    for latency_s in (0.2, 0.3, 0.4):
        op, ref = operator("lavqa", latency_s)
        # risk appears at step 250 (inside the window, which opens 300 steps before the maneuver)
        script = RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0)
        plans, _ = drive(op, ref, script, 400)
        q = op.log[0]
        assert q["asked_s"] == pytest.approx(2.5) and q["answer"] == "Yield"
        asked = int(round(q["asked_s"] / DT))
        effect = asked + int(round(latency_s / DT))
        assert q["effect_s"] == pytest.approx(effect * DT)
        assert all(not p.is_stop for p in plans[:effect]), "braked before the answer arrived"
        assert plans[effect].is_stop and plans[effect].stop_s_m == pytest.approx(ref.conflict_s_m)
        assert op.record(DT)["brake_time_s"] == pytest.approx(effect * DT)


def test_zero_latency_answers_take_effect_the_step_they_are_asked():
    op, ref = operator("zero_latency", 0.4)
    script = RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0)
    plans, _ = drive(op, ref, script, 300)
    assert op.log[0]["asked_s"] == op.log[0]["effect_s"] == pytest.approx(2.5)
    assert not plans[249].is_stop and plans[250].is_stop


@pytest.mark.parametrize("name, perceived", [("baseline", 0.0), ("lavqa", 0.3), ("zero_latency", 0.0)])
def test_methods_differ_only_in_the_latency_the_operator_perceives(name, perceived):
    op, ref = operator(name, 0.3)
    script = RiskScript(lambda k, tau: 0.02 * (k - 240) if k >= 240 else 0.0)
    drive(op, ref, script, 300)
    asked_steps = {int(round(e["asked_s"] / DT)) for e in op.log}
    # at question steps the operator looks at LICP(t, perceived tau); the trigger always at LICP(t, 0)
    taus_at_questions = {tau for step, tau, _ in script.asked if step in asked_steps and tau != 0.0}
    assert taus_at_questions == ({perceived} if perceived else set())
    assert all(tau == 0.0 for step, tau, _ in script.asked if step not in asked_steps)


def test_the_best_effort_operator_thresholds_the_perceived_risk_at_lambda():
    for lam in (0.1, 0.3, 0.5):
        op, ref = operator("baseline", 0.2, dataclasses.replace(VARIANT, risk_threshold=lam))
        script = RiskScript(lambda k, tau: 0.01 * (k - 200) if k >= 200 else 0.0)  # rises 1 per second
        drive(op, ref, script, 320)
        for e in op.log:
            assert e["answer"] == ("Yield" if e["perceived_risk"] > lam else "Turn"), e
        assert {e["answer"] for e in op.log} == {"Yield", "Turn"}


def test_a_stop_that_cannot_be_made_before_the_conflict_is_rejected_and_the_ego_carries_on():
    op, ref = operator("lavqa", 0.2)
    # risk appears at 4.6 s: the answer arrives 0.2 s before the conflict at 10 m/s (2 m: 25 m/s^2 needed)
    script = RiskScript(lambda k, tau: 0.9 if k >= 460 else 0.0)
    plans, _ = drive(op, ref, script, 520)
    first = op.log[0]
    assert first["status"].startswith("rejected: infeasible: stopping before the conflict needs")
    assert not any(p.is_stop for p in plans)
    rec = op.record(DT)
    assert rec["rejected"] >= 1 and "infeasible" in rec["rejections"] and not rec["braked"]


def test_an_answer_to_a_superseded_question_is_rejected_as_outdated():
    op, ref = operator("lavqa", 0.3)
    script = RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0)
    drive(op, ref, script, 260)  # question 1 about "obstacle" is pending
    script.obstacle = "other"  # another obstacle is now the closest: a new question supersedes it
    drive(op, ref, script, 60, start_step=260)
    assert op.log[0]["status"].startswith("rejected: outdated: answers question 1, superseded by question 2")
    assert op.log[1]["trigger"] == "superseded" and op.log[1]["status"] == "executed"


def test_a_waypoint_behind_the_ego_is_outdated_and_one_ahead_is_a_stop_there():
    ref = straight_reference()
    behind = lambda q, p: "waypoint (5, 0)"  # noqa: E731  (x = 5 m is passed long before)
    op, _ = operator("lavqa", 0.3, ref=ref, respond=behind)
    drive(op, ref, RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0), 300)
    assert op.log[0]["status"].startswith("rejected: outdated: waypoint")
    ahead = lambda q, p: "go to 45, 0.5"  # noqa: E731
    op, _ = operator("lavqa", 0.3, ref=ref, respond=ahead)
    plans, states = drive(op, ref, RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0), 700)
    assert op.log[0]["status"] == "executed" and plans[-1].stop_s_m == pytest.approx(45.0, abs=0.1)
    assert states[-1].v_mps == 0.0 and states[-1].s_m <= 45.0 + 1e-9


@pytest.mark.parametrize("text", ["maybe later", "", "turn, no, yield", "42"])
def test_an_unparsable_answer_is_recorded_and_the_ego_keeps_its_plan(text):
    op, ref = operator("lavqa", 0.2, respond=lambda q, p: text)
    plans, _ = drive(op, ref, RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0), 300)
    assert op.log[0]["status"].startswith("parse error:")
    assert not any(p.is_stop for p in plans)


def test_an_operator_that_raises_is_recorded_not_raised():
    def broken(q, p):
        raise RuntimeError("network down")

    op, ref = operator("lavqa", 0.2, respond=broken)
    drive(op, ref, RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0), 300)
    assert "network down" in op.log[0]["answer"] and op.log[0]["status"].startswith("parse error")


@pytest.mark.parametrize(
    "answer, kind",
    [
        ("PROCEED", "go"),
        ("  Turn  ", "go"),
        ("Yes, go ahead", "go"),
        ("Wait", "stop"),
        ("hold", "stop"),
        ("Yield!", "stop"),
    ],
)
def test_the_words_of_table_i_and_synonyms_are_executed(answer, kind):
    op, ref = operator("lavqa", 0.2, respond=lambda q, p: answer)
    plans, _ = drive(op, ref, RiskScript(lambda k, tau: 0.9 if k >= 250 else 0.0), 300)
    assert op.log[0]["status"] == "executed"
    assert plans[-1].is_stop == (kind == "stop")


def test_a_yielding_ego_asks_again_and_goes_once_the_obstacle_has_passed():
    op, ref = operator("lavqa", 0.3)
    # dangerous from 2.5 s to 9 s (the ego stops at about 7 s), then clear
    script = RiskScript(lambda k, tau: 0.9 if 250 <= k < 900 else 0.0)
    plans, states = drive(op, ref, script, 1600)
    stop_at = next(i for i, p in enumerate(plans) if p.is_stop)
    go_at = next(i for i, p in enumerate(plans) if i > stop_at and not p.is_stop)
    assert [e["trigger"] for e in op.log[1:3]] == ["yielding", "yielding"]
    assert go_at >= 900 + 30 - 1  # the go was asked once the risk had gone, and took 0.3 s
    assert min(s.v_mps for s in states[stop_at:go_at]) == 0.0  # it did stop
    assert states[-1].s_m > ref.conflict_s_m  # and then completed its maneuver
    assert max(s.s_m for s in states[:go_at]) <= ref.conflict_s_m + 1e-9


def test_no_question_outside_the_approach_window_or_without_an_obstacle():
    spec = dataclasses.replace(VARIANT, approach_s=1.0)
    op, ref = operator("lavqa", 0.2, spec)
    drive(op, ref, RiskScript(lambda k, tau: 0.9), 399)  # window opens at step 500 - 100
    assert op.log == []
    op, ref = operator("lavqa", 0.2, spec)
    empty = Scene()
    state = EgoState(float(ref.s_m[450]), 10.0)
    for k in range(450, 470):
        op.plan(k, state, empty)
    assert op.log == []


def test_triggers_rising_risk_and_uncertainty():
    op, ref = operator("baseline", 0.2)
    flat = RiskScript(lambda k, tau: 0.05)  # constant risk: rises once, at the first check
    drive(op, ref, flat, 400)
    assert [e["trigger"] for e in op.log] == ["rising risk"]
    op, ref = operator("baseline", 0.2)
    unsure = RiskScript(lambda k, tau: 0.0, sd=2.0)
    drive(op, ref, unsure, 300)
    assert op.log and all(e["trigger"] == "uncertainty" for e in op.log)
    # one question at a time, a new one when the answer has taken effect
    steps = [round(e["asked_s"] / DT) for e in op.log]
    assert all(b - a == 20 for a, b in zip(steps, steps[1:]))


def test_the_record_is_json_and_counts_what_happened():
    op, ref = operator("lavqa", 0.3)
    drive(op, ref, RiskScript(lambda k, tau: 0.9 if 250 <= k < 550 else 0.0), 900)
    rec = op.record(DT)
    log = json.loads(rec["question_log"])
    assert rec["questions"] >= len(log) >= 2 and rec["executed"] + rec["rejected"] <= rec["questions"]
    assert rec["first_question"] == "Can I turn right before the cross-traffic red car?"
    assert rec["peak_perceived_risk"] == pytest.approx(0.9) and rec["braked"]
    assert rec["answers"].split(";")[0] == "Yield"
    assert all(set(e) >= {"id", "text", "options", "asked_s", "effect_s", "answer", "status"} for e in log)


def test_proceed_has_the_same_columns_and_no_questions():
    p = make_method("proceed", latency_s=0.3, reference=straight_reference())
    rec = p.record(DT)
    op, _ = operator()
    assert set(rec) == set(op.record(DT)) and rec["questions"] == 0 and math.isnan(rec["first_question_s"])


@pytest.mark.parametrize(
    "key, value",
    [
        ("risk_threshold", 0.0),
        ("risk_threshold", 1.0),
        ("horizon_s", 0.0),
        ("horizon_s", 11.0),
        ("approach_s", -1.0),
        ("question_interval_s", 0.0),
    ],
)
def test_operator_settings_out_of_range_are_refused(key, value):
    from lavqa_sumo.core.config import FieldError

    with pytest.raises(FieldError) as exc:
        OperatorSpec(**{key: value})
    assert exc.value.key == key


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown method 'oracle'"):
        make_method("oracle", latency_s=0.2, reference=straight_reference())


def test_remote_operator_type():
    op, _ = operator()
    assert isinstance(op, RemoteOperator) and op.needs_scene
    assert op.plan(0, EgoState(0.0, 10.0), Scene()) is EgoPlan.CONTINUE


def test_the_latest_feasible_stop_is_where_the_planner_starts_rejecting_stops():
    from lavqa_sumo.decision.vqa import Answer, check_answer
    from lavqa_sumo.study.lookahead import latest_feasible_stop_s

    ref = straight_reference()  # 10 m/s, conflict at 50 m: a 9 m/s^2 stop needs 5.56 m, so the last is 44.4 m
    t_last = latest_feasible_stop_s(ref, 9.0)
    assert t_last == pytest.approx(4.44)
    k = int(round(t_last / DT))
    for kk, ok in ((k, True), (k + 1, False)):
        reason = check_answer(
            Answer(1, "stop"),
            current_question_id=1,
            ego_s_m=float(ref.s_m[kk]),
            ego_v_mps=10.0,
            conflict_s_m=ref.conflict_s_m,
            emergency_decel_mps2=9.0,
        )
        assert (reason is None) == ok


@pytest.mark.parametrize("name", method_names())
def test_every_registered_method_keeps_the_protocol(name):
    """A method added to the registry is checked here without editing the test."""
    info = REGISTRY[name]
    assert info.name == name and info.help
    m = make_method(name, latency_s=0.3, reference=straight_reference(), step_s=DT)
    assert isinstance(m.needs_scene, bool) and m.name == name
    assert isinstance(m.plan(0, EgoState(0.0, 10.0), Scene()), EgoPlan)
    assert set(m.record(DT)) == set(empty_record())


def test_the_registry_refuses_a_name_twice():
    with pytest.raises(ValueError, match="registered twice"):
        register("proceed", "again")(lambda ctx: None)


# --- the cadence variant: questions at a fixed cadence, several in flight, and stop answers that brake at once ---


def test_the_default_is_the_reconstructed_loop():
    """Issue 36: a decision every 0.1 s, a stop that brakes at once along the path and that a go releases,
    the harness's full brake, the baseline judging the scene now (tau counted once, in its answer's
    delay or in its perception, whichever the criterion chose: tests/test_perception_criterion.py)."""
    spec = OperatorSpec()
    assert (spec.trigger, spec.question_interval_s, spec.yield_mode, spec.yield_decel, spec.baseline_view) == (
        "cadence",
        0.1,
        "brake",
        "emergency",
        "fresh",
    )


def test_with_the_cadence_the_ego_asks_every_interval_through_its_window_with_several_questions_in_flight():
    op, ref = operator("lavqa", 0.3, dataclasses.replace(CADENCE, approach_s=2.0))
    plans, states = drive(op, ref, RiskScript(lambda k, tau: 0.0), 1000)
    steps = [round(e["asked_s"] / DT) for e in op.log]
    assert steps[0] == 300  # the window opens 2 s before the maneuver (step 500)
    assert all(b - a == 10 for a, b in zip(steps, steps[1:]))  # every 0.1 s, whatever is in flight
    assert max(s.s_m for s in states[: steps[-1] + 1]) < ref.s_m[ref.maneuver_end_step]  # until its end
    assert steps[-1] >= ref.maneuver_end_step - 10
    assert {e["trigger"] for e in op.log} == {"cadence"}
    assert all(e["status"] == "executed" for e in op.log)  # each takes effect tau later, none outdated


@pytest.mark.parametrize("name", ["baseline", "lavqa"])
def test_every_method_is_asked_at_the_same_times(name):
    fn = lambda k, tau: min(1.0, max(0.0, 0.01 * (k + tau / DT - 420)))  # noqa: E731
    op, ref = operator(name, 0.3, CADENCE)
    drive(op, ref, RiskScript(fn), 700)
    ref_op, _ = operator("zero_latency", 0.3, CADENCE)
    drive(ref_op, ref, RiskScript(lambda k, tau: 0.0), 700)
    # with the ego never stopped (risk 0), when questions are asked does not depend on the method
    assert [e["asked_s"] for e in op.log][:5] == [e["asked_s"] for e in ref_op.log][:5]


def test_a_stop_answer_brakes_at_once_at_the_stated_deceleration_and_is_never_infeasible():
    for yield_decel, decel in (("decel", LIMITS.decel_mps2), ("emergency", LIMITS.emergency_decel_mps2)):
        op, ref = operator("lavqa", 0.2, dataclasses.replace(CADENCE, yield_decel=yield_decel))
        # risk appears at 4.6 s: too late for a stop before the maneuver (the variant rejects it)
        script = RiskScript(lambda k, tau: 0.9 if k >= 460 else 0.0)
        plans, states = drive(op, ref, script, 900)
        first_stop = next(i for i, p in enumerate(plans) if p.is_stop)
        assert first_stop == 480  # asked at 4.6 s, in effect 0.2 s later
        assert plans[first_stop] == EgoPlan.brake_now(decel)
        dv = states[first_stop].v_mps - states[first_stop + 1].v_mps
        assert dv == pytest.approx(decel * DT)
        stop_time = 10.0 / decel
        assert states[first_stop + int(stop_time / DT) + 2].v_mps == 0.0  # to a standstill
        assert states[first_stop + 1].s_m > ref.conflict_s_m - 2.0  # braked where it was, not at a line
        rec = op.record(DT)
        assert rec["rejected"] == 0 and rec["braked"] and rec["brake_time_s"] == pytest.approx(4.8)
        assert all(s.v_mps == 0.0 for s in states[first_stop + int(stop_time / DT) + 2 :])  # and holds


def test_a_go_answer_releases_a_yield_and_the_release_is_counted():
    op, ref = operator("lavqa", 0.3, CADENCE)
    # dangerous from 3 s to 6 s, clear after: the ego brakes, stands, and is released by a go
    script = RiskScript(lambda k, tau: 0.9 if 300 <= k < 600 else 0.0)
    plans, states = drive(op, ref, script, 1600)
    stop_at = next(i for i, p in enumerate(plans) if p.is_stop)
    go_at = next(i for i, p in enumerate(plans) if i > stop_at and not p.is_stop)
    assert stop_at == 330 and go_at == 630  # the first yield and the first go, each 0.3 s after asking
    rec = op.record(DT)
    assert rec["released"] == 1 and rec["braked"]
    assert states[-1].s_m > ref.s_m[ref.maneuver_end_step]  # it completed its maneuver after all


def test_the_operator_judges_the_risk_of_proceeding_after_tau_of_what_the_ego_is_doing():
    op, ref = operator("lavqa", 0.3, CADENCE)
    script = RiskScript(lambda k, tau: 0.9 if 300 <= k < 600 else 0.0)
    drive(op, ref, script, 700)
    asked = {round(e["asked_s"] / DT) for e in op.log}
    plans_at_questions = {plan for step, tau, plan in script.asked if step in asked and tau == 0.3}
    assert EgoPlan.CONTINUE in plans_at_questions and any(p.is_stop for p in plans_at_questions)


class StaleScript(RiskScript):
    """A scene whose past is the same risk function ``steps`` steps earlier (``stale_risk``)."""

    def scene(self, step):
        base = super().scene(step)

        def stale_risk(steps, plan):
            self.asked.append((step, ("stale", steps), plan))
            return self.fn(step - steps, 0.0)

        return dataclasses.replace(base, stale_risk=stale_risk)


def test_the_stale_baseline_judges_the_scene_of_tau_ago_as_if_current():
    fn = lambda k, tau: 0.9 if k >= 250 else 0.0  # noqa: E731 - the risk the current scene shows from step 250
    firsts = {}
    for name in ("baseline", "baseline_stale"):
        op, ref = operator(name, 0.3, spec=CADENCE)  # the default cadence: asked every 0.1 s
        script = StaleScript(fn)
        drive(op, ref, script, 400)
        firsts[name] = next(int(round(e["asked_s"] / DT)) for e in op.log if e["answer"] == "Yield")
        asked_steps = {int(round(e["asked_s"] / DT)) for e in op.log}
        stale = {(step, tau) for step, tau, _ in script.asked if isinstance(tau, tuple)}
        if name == "baseline":
            assert not stale  # the fresh view never looks back
        else:  # only at questions, and the whole of tau back
            assert stale and {tau for _, tau in stale} == {("stale", 30)} and {s for s, _ in stale} <= asked_steps
    assert firsts["baseline"] == 250 and firsts["baseline_stale"] >= 280  # it sees the risk 30 steps late
    with pytest.raises(ValueError, match="stale view"):
        RemoteOperator(
            "x", latency_s=0.3, perceived_tau_s=0.0, spec=VARIANT, reference=straight_reference(), situation="merge",
            vehicle="car", emergency_decel_mps2=9.0, step_s=DT, signal="ttc", stale_view=True,
        )  # fmt: skip


def test_an_instance_is_over_once_a_go_answer_takes_effect_and_a_stop_keeps_it_open():
    rising = lambda k, tau: min(1.0, 0.02 * (k - 240)) if k >= 240 else 0.0  # noqa: E731 - crosses 0.3 at 255
    logs = {}
    for trigger in ("rising_risk", "instance"):
        op, ref = operator("baseline", 0.3, spec=dataclasses.replace(CADENCE, trigger=trigger))
        drive(op, ref, RiskScript(rising), 600)
        logs[trigger] = op.log
    first = logs["instance"][0]
    assert first["answer"] == "Turn" and first == logs["rising_risk"][0]  # the same first question
    assert len(logs["instance"]) == 1  # the go answer took effect 0.3 s later: the maneuver is committed
    assert any(e["answer"] == "Yield" for e in logs["rising_risk"])  # the variant kept asking as risk rose
    # a stop answer leaves the instance open: the yielding ego asks again until a go answer commits it
    op, ref = operator("baseline", 0.3, spec=dataclasses.replace(CADENCE, trigger="instance"))
    drive(op, ref, RiskScript(lambda k, tau: 0.9 if 240 <= k < 400 else 0.0), 900)
    answers = [e["answer"] for e in op.log]
    assert answers[0] == "Yield" and answers[-1] == "Turn" and "Turn" not in answers[:-1]
    assert [e["trigger"] for e in op.log][1:] == ["yielding"] * (len(answers) - 1)


def test_the_baseline_judges_the_scene_tau_old_when_its_view_is_stale_and_lavqa_does_not():
    spec = dataclasses.replace(CADENCE, baseline_view="stale")
    for name, steps in (("baseline", 30), ("lavqa", 0), ("zero_latency", 0), ("ttc", 0), ("baseline_stale", 30)):
        assert operator(name, 0.3, spec=spec)[0].stale_view_steps == steps, name
    assert operator("baseline", 0.3, spec=CADENCE)[0].stale_view_steps == 0  # the fresh view
    assert operator("baseline", 0.3, spec=OperatorSpec(baseline_view="stale"))[0].stale_view_steps == 30
    with pytest.raises(ValueError, match="must be one of fresh, stale"):
        OperatorSpec(baseline_view="old")


class _Untouchable:
    """A scene that fails when read: a step that cannot ask must not look at it."""

    def __getattr__(self, name):
        raise AssertionError(f"the scene was read ({name}) on a step that cannot ask")


def test_a_step_that_cannot_ask_returns_the_current_plan_without_reading_the_scene():
    """The operator's short way out (issue 26): before the question window, and once a go answer took
    effect (the instance is over), nothing is in flight and nothing can be asked; the plan is the current
    one and the scene is not read."""
    op, ref = operator("lavqa", 0.3, spec=dataclasses.replace(VARIANT, trigger="instance"))
    start = op.trigger.window_start_s_m
    before = EgoState(start - 5.0, 10.0)
    assert op.plan(0, before, _Untouchable()) is op.executor.current
    # the risk rises now (a question) but not at t + tau (the answer is "go")
    script = RiskScript(lambda k, tau: 0.5 if tau == 0.0 and k >= 250 else 0.0)
    drive(op, ref, script, 900)
    assert op.trigger.done and not op.pending and op.log
    inside = EgoState(start + 1.0, 10.0)
    assert op.plan(901, inside, _Untouchable()) is op.executor.current

"""Where the one latency lies (``OperatorSpec.latency_placement``, issue 36): in the decision (the answer
takes effect tau late) or in the perception (the observations are tau old, the answer acts at once).

Counted once, the information behind every operator's answer is at most tau old when the answer takes
effect, for every method and placement; the stale double count (``baseline_view = "stale"`` with the
decision placement) is the variant whose baseline exceeds it. At tau = 0 the baseline, LAVQA and the
zero-latency operator coincide, row by row, on real SUMO."""

import dataclasses

import pytest

from lavqa_sumo.core.config import FieldError
from lavqa_sumo.decision.methods import OperatorSpec, Scene, operator_methods
from lavqa_sumo.ego.control import EgoState
from lavqa_sumo.study.latency import LatencySpec
from lavqa_sumo.study.sweep import SweepConfig
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed
from tests.test_operator import operator, straight_reference

PER_STEP = OperatorSpec(trigger="cadence", question_interval_s=0.01, yield_mode="brake", baseline_view="fresh")
"""Decisions every step, the brake released by a go, the latency counted once (issue 36's candidates)."""
PLACEMENTS = {
    "decision": PER_STEP,
    "perception": dataclasses.replace(PER_STEP, latency_placement="perception"),
}
SIMULATED = tuple(m for m in operator_methods() if not m.startswith("human_"))


def test_the_perception_placement_refuses_the_stale_baseline_and_a_drawn_latency():
    with pytest.raises(FieldError, match="count the latency twice"):
        OperatorSpec(latency_placement="perception", baseline_view="stale")  # the former default
    with pytest.raises(FieldError, match="must be one of decision, perception"):
        OperatorSpec(latency_placement="network")
    with pytest.raises(FieldError, match="the perception placement does not model"):
        SweepConfig(operator=PLACEMENTS["perception"], latency=LatencySpec(kind="lognormal", sigma=0.3))


@pytest.mark.parametrize("name, stale, ahead, delay", [
    ("baseline", 30, 0, 0), ("lavqa", 30, 30, 0), ("zero_latency", 0, 0, 0),
    ("ttc", 30, 0, 0), ("ttc_lavqa", 30, 30, 0),
])  # fmt: skip
def test_under_the_perception_placement_the_view_is_tau_old_and_the_answer_acts_at_once(name, stale, ahead, delay):
    op, _ = operator(name, 0.3, spec=PLACEMENTS["perception"])
    assert (op.stale_view_steps, op.ahead_steps, op.delay_steps) == (stale, ahead, delay)
    op, _ = operator(name, 0.3, spec=PLACEMENTS["decision"])
    assert (op.stale_view_steps, op.ahead_steps, op.delay_steps) == (0, 0, 0 if name == "zero_latency" else 30)


def test_the_perception_placement_judges_the_stale_view_with_lavqa_looking_tau_further():
    """A scene whose stale risk is high only when predicted ahead: LAVQA (ahead = tau) says stop, the
    baseline (ahead = 0) says go, both at once; every answer's information is tau old when it acts."""
    calls = []

    def stale_risk(steps, plan, ahead_steps=0):
        calls.append((steps, ahead_steps))
        return 0.9 if ahead_steps else 0.0

    scene = Scene(("obstacle",), (0.3,), lambda tau, plan: 0.0, stale_risk=stale_risk)
    answers = {}
    for name in ("baseline", "lavqa"):
        op, ref = operator(name, 0.3, spec=PLACEMENTS["perception"], ref=straight_reference())
        state = EgoState(float(ref.s_m[300]), float(ref.speed_mps[300]))
        op.plan(300, state, scene)
        answers[name] = op.log[0]
        assert op.log[0]["effect_s"] == op.log[0]["asked_s"] and op.log[0]["status"] == "executed"
        assert op.timings == [(300, 270, 300)]
    assert (answers["baseline"]["perceived_risk"], answers["lavqa"]["perceived_risk"]) == (0.0, 0.9)
    assert answers["baseline"]["answer"] != answers["lavqa"]["answer"]  # go, and stop
    assert calls == [(30, 0), (30, 30)]


def _ages(simulator, sc, method, spec, latency_ms, seed_base=777):
    seed = trial_seed(seed_base, sc.name, 0)
    r = run_trial(simulator, sc, TrialConfig(method=method, latency_ms=latency_ms, trial=0, seed=seed, operator=spec))
    assert r.row["error"] == ""
    return r, [effect - info for _asked, info, effect in r.answer_timings]


COUNTED_ONCE = [
    (placement, m) for placement in sorted(PLACEMENTS) for m in SIMULATED
    if not (m == "baseline_stale" and placement == "decision")  # the double count by name: below
]  # fmt: skip


@pytest.mark.sumo
@pytest.mark.parametrize("placement, method", COUNTED_ONCE)
def test_every_answer_acts_on_information_at_most_tau_old(simulator, scenarios, placement, method):
    """On real SUMO (the right turn, 300 ms, a decision every 0.1 s to keep it short): every answer that
    takes effect rests on observations at most tau old, and exactly tau for a delayed operator."""
    spec = dataclasses.replace(PLACEMENTS[placement], question_interval_s=0.1)
    r, ages = _ages(simulator, scenarios["right_turn"], method, spec, 300.0)
    assert len(ages) >= 10  # asked through the approach window
    tau_steps = 0 if method == "zero_latency" else 30
    assert set(ages) == {tau_steps}
    if placement == "perception":
        assert all(effect == asked for asked, _info, effect in r.answer_timings)  # the answer acts at once


@pytest.mark.sumo
def test_the_stale_double_count_gives_the_baseline_two_tau(simulator, scenarios):
    """The former default's baseline (its view tau old, its answer tau late): 2 tau, the variant the
    property above excludes."""
    spec = dataclasses.replace(PLACEMENTS["decision"], question_interval_s=0.1, baseline_view="stale")
    _, ages = _ages(simulator, scenarios["right_turn"], "baseline", spec, 300.0)
    assert ages and set(ages) == {60}
    _, ages = _ages(simulator, scenarios["right_turn"], "baseline_stale", PLACEMENTS["decision"], 300.0)
    assert ages and set(ages) == {60}  # the method of that name, whatever the baseline's view


TAU0_SPECS = {**PLACEMENTS, "default": OperatorSpec()}


@pytest.mark.sumo
@pytest.mark.parametrize("reading", sorted(TAU0_SPECS))
def test_at_zero_latency_the_operators_coincide_row_by_row(simulator, scenarios, reading):
    """tau = 0: the baseline, LAVQA and the zero-latency operator give the same trial, every column but
    the method's name, in each paper scenario (two trials each, the calibration seed)."""
    spec = TAU0_SPECS[reading]
    for name in ("merge", "right_turn", "left_turn"):
        sc = scenarios[name]
        for trial in range(2):
            seed = trial_seed(777, sc.name, trial)
            configs = [
                TrialConfig(method=m, latency_ms=0.0, trial=trial, seed=seed, operator=spec)
                for m in ("baseline", "lavqa", "zero_latency")
            ]
            rows = [run_trial(simulator, sc, c).row for c in configs]
            assert rows[0]["questions"] > 0
            strip = [{k: v for k, v in r.items() if k != "method"} for r in rows]
            assert strip[0] == strip[1] == strip[2], (name, trial)

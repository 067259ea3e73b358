"""A person as the operator, without the browser: the human question loop on real SUMO through a
stand-in channel (answers after a stated response time), the console's channel, pacer, study order and
command line. The browser test (tests/test_console_browser.py) runs the whole console."""

from __future__ import annotations

import json
import queue
import subprocess
import sys

import numpy as np
import pytest

from lavqa_sumo.console.runner import ConsoleChannel, Pacer, TrialAborted
from lavqa_sumo.console.study import ConsoleConfig, study_order
from lavqa_sumo.decision.human import HumanAnswer
from lavqa_sumo.decision.latency import LatencyModel
from lavqa_sumo.decision.methods import interactive_methods, method_names
from lavqa_sumo.decision.vqa import make_question
from lavqa_sumo.study.trial import TrialConfig, run_trial, trial_seed

STEP_S = 0.01


class ScriptedPerson:
    """A stand-in for the page: sees a question ``uplink`` steps after it is asked and answers
    ``response_s`` later (``answer(question_id) -> text or None``, None: never answers)."""

    def __init__(self, response_s=0.6, answer=lambda qid: "yield", tau_s=1.0):
        self.response_s, self.answer, self.tau_s = response_s, answer, tau_s
        self.step = 0
        self.on_screen: dict[int, int] = {}  # question id -> step it is shown at
        self.asked: list[tuple[int, int, int]] = []  # (id, asked step, uplink steps)
        self.withdrawn: list[int] = []
        self.acks: list[tuple[int, float]] = []

    def tick(self, view):
        self.step = view.k

    def ask(self, question, step, uplink_steps, info):
        self.asked.append((question.question_id, step, uplink_steps))
        self.on_screen[question.question_id] = step + uplink_steps

    def withdraw(self, question_id, reason):
        self.withdrawn.append(question_id)
        self.on_screen.pop(question_id, None)

    def answers(self):
        out = []
        for qid, shown in list(self.on_screen.items()):
            text = self.answer(qid)
            # the answer reaches the vehicle's side when the person has answered (arrival time)
            if text is not None and self.step >= shown + round(self.response_s / STEP_S):
                out.append(HumanAnswer(qid, text, self.response_s, {"via": "script"}))
                del self.on_screen[qid]
        return out

    def lavqa_tau_s(self):
        return self.tau_s

    def acknowledge(self, question_id, effect_s, response_s):
        self.acks.append((question_id, effect_s))


def human_trial(simulator, scenarios, method="human_lavqa", person=None, latency=None, trial=0, name="right_turn"):
    sc = scenarios[name]
    person = person or ScriptedPerson()
    config = TrialConfig(
        method=method,
        latency_ms=400.0,
        trial=trial,
        seed=trial_seed(2026, sc.name, trial),
        latency=latency or LatencyModel.fixed(0.4),
        human=person,
        on_step=person.tick,
    )
    return run_trial(simulator, sc, config), person


def test_human_methods_are_registered_but_not_for_sweeps():
    assert set(interactive_methods()) == {"human_baseline", "human_lavqa"}
    assert not set(interactive_methods()) & set(method_names())
    from lavqa_sumo.core.config import InputError
    from lavqa_sumo.study.sweep import SweepConfig, sweep_config_from_file

    with pytest.raises(Exception, match="needs a person"):
        SweepConfig(methods=("proceed", "human_lavqa"))
    assert callable(sweep_config_from_file) and InputError  # the sweep's file path raises the same check


@pytest.mark.sumo
def test_an_answer_takes_effect_at_asked_plus_network_plus_response(simulator, scenarios):
    result, person = human_trial(simulator, scenarios, person=ScriptedPerson(response_s=0.63))
    row = result.row
    log = json.loads(row["question_log"])
    assert row["questions"] >= 2 and row["answered"] == row["questions"] - row["unanswered"]
    for e in log:
        if e["status"] == "executed":
            assert e["effect_s"] == pytest.approx(e["asked_s"] + 0.4 + 0.63, abs=STEP_S / 2)
            assert e["shown_s"] == pytest.approx(e["asked_s"] + 0.2, abs=1e-9)  # half the network before
            assert e["response_ms"] == pytest.approx(630.0)
    # the first stop's effect is when the ego started braking
    first = log[0]
    assert first["answer"] == "yield" and row["braked"]
    assert row["brake_time_s"] == pytest.approx(first["effect_s"], abs=1e-9)
    # one question in flight: the next is asked no earlier than the previous answer took effect
    asked = [a[1] for a in person.asked]
    effects = [round(e / STEP_S) for _, e in person.acks]
    assert all(nxt >= eff for nxt, eff in zip(asked[1:], effects))
    assert row["question_network_ms"].split(";") == ["400"] * row["questions"]
    assert row["late_answers"] == 0


@pytest.mark.sumo
def test_a_go_answer_lets_the_ego_complete_and_an_unanswered_question_is_withdrawn(simulator, scenarios):
    sc = scenarios["right_turn"]
    proceed = run_trial(simulator, sc, TrialConfig("proceed", 400.0, 0, trial_seed(2026, sc.name, 0))).row
    result, person = human_trial(simulator, scenarios, person=ScriptedPerson(answer=lambda qid: "turn"))
    assert not result.row["braked"] and result.row["answered"] >= 1
    for k in ("collided", "completed", "min_distance_m"):  # always go: the ego drives as with no operator
        assert result.row[k] == proceed[k]
    silent, p2 = human_trial(simulator, scenarios, person=ScriptedPerson(answer=lambda qid: None))
    row = silent.row
    assert row["questions"] == 1 and row["answered"] == 0 and row["unanswered"] == 1
    assert p2.withdrawn == [1]  # withdrawn once the maneuver was over
    assert json.loads(row["question_log"])[0]["status"].startswith("withdrawn")
    assert row["rejected"] == 0  # an unanswered question is not a rejected answer
    # nobody answered: the ego went on as a proceeding ego does
    assert (row["collided"], row["min_distance_m"]) == (proceed["collided"], proceed["min_distance_m"])


@pytest.mark.sumo
def test_a_late_answer_takes_effect_at_once_and_is_recorded(simulator, scenarios):
    class Late(ScriptedPerson):
        def answers(self):  # the key press says 0.1 s, but the answer arrives a second after it is shown
            out = []
            for qid, shown in list(self.on_screen.items()):
                if self.step >= shown + 100:
                    out.append(HumanAnswer(qid, "yield", 0.1))
                    del self.on_screen[qid]
            return out

    result, person = human_trial(simulator, scenarios, person=Late())
    row, log = result.row, json.loads(result.row["question_log"])
    assert row["late_answers"] >= 1
    e = log[0]
    assert e["late_ms"] > 0
    assert e["effect_s"] == pytest.approx(e["shown_s"] + 1.0, abs=STEP_S / 2)


@pytest.mark.sumo
def test_drawn_network_delays_are_seeded_and_paired_across_views(simulator, scenarios):
    net = LatencyModel("lognormal", 0.4, 0.5)
    rows = {
        m: human_trial(simulator, scenarios, method=m, latency=net)[0].row for m in ("human_baseline", "human_lavqa")
    }
    again = human_trial(simulator, scenarios, method="human_lavqa", latency=net)[0].row
    delays = {m: [float(v) for v in r["question_network_ms"].split(";")] for m, r in rows.items()}
    assert len(set(delays["human_lavqa"])) == len(delays["human_lavqa"]) > 1  # drawn per question
    n = min(len(d) for d in delays.values())
    assert delays["human_baseline"][:n] == delays["human_lavqa"][:n]  # the k-th question, the same delay
    assert again["question_network_ms"] == rows["human_lavqa"]["question_network_ms"]
    log = json.loads(rows["human_lavqa"]["question_log"])
    for e in log:
        if e["status"] == "executed":
            assert e["effect_s"] == pytest.approx(e["asked_s"] + e["network_ms"] / 1e3 + 0.6, abs=STEP_S / 2 + 1e-9)


def test_the_console_channel_shows_a_question_after_its_uplink_and_reads_answers():
    commands, sent = queue.Queue(), []
    ch = ConsoleChannel(commands, sent.append, STEP_S, LatencyModel.fixed(0.3), responses_ms=(800.0, 1200.0, 900.0))
    assert ch.lavqa_tau_s() == pytest.approx(0.3 + 0.9)  # network + the person's median response so far
    q = make_question("right_turn", "red car", 1, 100)
    ch.ask(q, 100, 15, {"network_ms": 300.0})
    ch.tick(114)
    assert sent == []
    ch.tick(115)
    assert [m["type"] for m in sent] == ["question"] and sent[0]["shown_s"] == pytest.approx(1.15)
    ch.ask(make_question("right_turn", "red car", 2, 200), 200, 15, {})
    ch.withdraw(2, "over")  # not yet on screen: never shown
    ch.tick(300)
    assert len([m for m in sent if m["type"] == "question"]) == 1
    ch.withdraw(1, "over")  # on screen: taken off
    assert sent[-1] == {"type": "withdraw", "id": 1, "reason": "over"}
    commands.put(("answer", HumanAnswer(1, "yield", 0.5)))
    ch.tick(301)
    assert [a.text for a in ch.answers()] == ["yield"] and ch.answers() == []
    commands.put(("abort", "the page was closed"))
    with pytest.raises(TrialAborted, match="page was closed"):
        ch.tick(302)
    assert ConsoleChannel(commands, sent.append, STEP_S, LatencyModel.fixed(0.3)).lavqa_tau_s() == pytest.approx(1.3)


def test_the_pacer_holds_each_step_to_wall_time_and_records_lag():
    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    p = Pacer(0.01, 2.0, clock=lambda: now[0], sleep=sleep)
    p.wait(0)
    now[0] += 0.005
    p.wait(1)  # due at 0.02 s of wall time (half speed)
    assert slept == [pytest.approx(0.015)]
    now[0] += 0.1  # a slow step
    p.wait(2)
    assert p.max_lag_s == pytest.approx(0.08) and p.behind_steps == 1 and p.max_lag_step == 2
    assert len(slept) == 1  # run at once, late
    # no burst to catch up: the next step is paced from the late one, a full step (at half speed) on
    p.wait(3)
    assert slept[1:] == [pytest.approx(0.02)] and p.slip_s == pytest.approx(0.08)
    # a lag within one step is caught up: the schedule stays where it was
    now[0] += 0.025
    p.wait(4)
    assert len(slept) == 2 and p.behind_steps == 1 and p.slip_s == pytest.approx(0.08)
    p.wait(5)
    assert slept[2] == pytest.approx(0.015)


@pytest.mark.parametrize("n", [2, 4, 10, 40])
def test_the_study_order_is_seeded_counterbalanced_and_paired(n):
    cfg = ConsoleConfig(mode="study", trials=n, seed=7)
    order = study_order(cfg)
    assert order == study_order(cfg) and order != study_order(ConsoleConfig(mode="study", trials=n, seed=8)) or n == 2
    assert len(order) == n
    for view in ("human_baseline", "human_lavqa"):
        assert sorted(t for t, m in order if m == view) == list(range(n // 2))  # every trial once per view
    blocks = [order[i : i + 2] for i in range(0, n, 2)]
    assert all({m for _, m in b} == {"human_baseline", "human_lavqa"} for b in blocks)
    if n > 2:
        assert all(b[0][0] != b[1][0] for b in blocks)  # a trial's two runs never back to back in a block
    if n >= 40:
        firsts = sum(b[0][1] == "human_lavqa" for b in blocks)
        assert 4 <= firsts <= 16  # each view first in about half the blocks (binomial(20, 0.5))


def test_a_single_view_runs_the_trials_in_order():
    assert study_order(ConsoleConfig(mode="baseline", trials=3)) == [(i, "human_baseline") for i in range(3)]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--mode", "study", "--trials", "3"], "--trials: a study runs each trial in both views: needs an even number"),
        (["--slowdown", "0.5"], "--slowdown: must be in [1, 20]"),
        (["--scenario", "nowhere"], "nowhere"),
        (["--network-kind", "lognormal"], "--network-sigma: a lognormal delay needs sigma > 0"),
        (["--mode", "tv"], "invalid choice"),
    ],
)
def test_bad_console_input_is_one_line_and_exit_2(tmp_path, args, message):
    p = subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.console", "--out", str(tmp_path / "o"), "--port", "0", *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2, p.stderr
    assert message in p.stderr and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()  # nothing written


def test_a_console_config_file_with_an_unknown_key_is_refused(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[console]\nmode = "lavqa"\nlatency = 3\n')
    p = subprocess.run(
        [sys.executable, "-m", "lavqa_sumo.console", "--config", str(f), "--port", "0", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and f"{f}: console.latency: unknown key" in p.stderr


def test_the_console_refuses_a_port_in_use(tmp_path):
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    port = s.getsockname()[1]
    try:
        p = subprocess.run(
            [sys.executable, "-m", "lavqa_sumo.console", "--port", str(port), "--out", str(tmp_path / "o")],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        s.close()
    assert p.returncode == 2 and f"--port: cannot listen on 127.0.0.1:{port}" in p.stderr


def test_lavqa_tau_of_a_drawn_network_is_its_quantile_plus_the_response():
    net = LatencyModel("lognormal", 0.3, 0.5, lavqa_quantile=0.9)
    ch = ConsoleChannel(queue.Queue(), lambda m: None, STEP_S, net)
    assert ch.lavqa_tau_s() == pytest.approx(0.3 * np.exp(0.5 * 1.2815515655446004) + 1.0)


def _view_frames(simulator, scenarios, network, expected):
    """The LAVQA view's frames of trial 0 of the right turn (no pacing: the view alone)."""
    from lavqa_sumo.console.runner import _View

    sc = scenarios["right_turn"]
    sent: list[dict] = []
    channel = ConsoleChannel(queue.Queue(), sent.append, STEP_S, network)
    view = _View(sc, channel, sent.append, True, STEP_S, expected=expected)

    def on_step(v):
        if v.k == 0:
            view.start(v.reference)
        channel.tick(v.k)
        view.step(v)

    seed = trial_seed(2026, sc.name, 0)
    config = TrialConfig("human_lavqa", 300.0, 0, seed, latency=network, human=channel, on_step=on_step)
    run_trial(simulator, sc, config)
    return [m for m in sent if m["type"] == "frame"]


@pytest.mark.sumo
def test_the_expected_view_is_the_plain_one_for_a_fixed_delay_and_within_its_nodes_for_a_drawn_one(
    simulator, scenarios
):
    fixed = LatencyModel.fixed(0.3)
    plain, expected = (_view_frames(simulator, scenarios, fixed, e) for e in (False, True))
    assert len(plain) == len(expected) > 50
    with_map = [(a, b) for a, b in zip(plain, expected) if a["licom"]]
    assert with_map and all(b["expected"] for _, b in with_map)
    for a, b in zip(plain, expected):  # one node: the same figure and map
        assert a["licp"] == pytest.approx(b["licp"], abs=1e-12)
        assert (a["licom"] or {}).get("values_b64") == (b["licom"] or {}).get("values_b64")
    drawn = LatencyModel("lognormal", 0.3, 0.8)
    tau_view = _view_frames(simulator, scenarios, drawn, False)
    exp_view = _view_frames(simulator, scenarios, drawn, True)
    risky = [b["licp"] for b in exp_view if b["licp"]]
    assert risky and max(risky) > 0.05  # the trial has a risky moment to compare at
    # the expectation smears the risk over the delay: it is nonzero at moments the single tau misses
    smeared = sum(1 for a, b in zip(tau_view, exp_view) if b["licp"] and b["licp"] > 1e-3 and a["licp"] < 1e-4)
    assert smeared > 0

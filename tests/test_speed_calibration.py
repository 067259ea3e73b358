"""The ego's speed-profile calibration (``calibrate_speeds``, issue 24 item 2): the criterion as stated,
the turn's speed limit in real SUMO, the from-rest start, and the command refusing the evaluation seed."""

from __future__ import annotations

import dataclasses
import math

import pytest

from lavqa_sumo.core.config import FieldError
from lavqa_sumo.scenario.load import load_scenario
from lavqa_sumo.scenario.schema import ManeuverSpec
from lavqa_sumo.sim.network import junction_lanes
from lavqa_sumo.study.reference import record_reference, turn_lane_speeds
from lavqa_sumo.study.speed_calibration import (
    FROM_REST_TOLERANCE_S,
    MAX_LATERAL_MPS2,
    PAPER_STRAIGHT_S,
    Candidate,
    _from_rest_start,
    candidate_scenario,
    candidates_for,
    choose,
    phase_distance,
)


def _row(admissible, distance, turn):
    return {"admissible": admissible, "phase_distance": distance, "turn_speed_mps": turn}


def test_the_criterion_chooses_the_admissible_profile_closest_to_the_papers_phases():
    assert phase_distance(90.0, 5.0, 2.5) == 0.0
    assert phase_distance(99.0, 5.5, 2.0) == pytest.approx(0.1 + 0.1 + 0.2)
    rows = [_row(False, 0.1, math.nan), _row(True, 0.7, 6.0), _row(True, 0.5, 5.0), _row(True, 0.9, 4.0)]
    assert choose(rows) == 2  # the inadmissible one is closer but not allowed
    tied = [_row(True, 0.5, 4.0), _row(True, 0.5, 6.0), _row(True, 0.5 + 1e-12, math.nan)]
    assert choose(tied) == 2  # equal distances: the faster turn, the network's the fastest
    assert choose([_row(False, 0.1, 6.0), _row(False, 0.2, 5.0)]) is None


def test_the_candidates_are_both_approaches_and_for_a_turn_every_turn_speed():
    turn, lane_change = candidates_for("turn"), candidates_for("lane_change")
    assert {c.approach for c in turn} == {c.approach for c in lane_change} == {"cruise", "from_rest"}
    assert Candidate("cruise", None) in turn and Candidate("cruise", 5.0) in turn
    assert all(c.turn_speed_mps is None for c in lane_change) and len(lane_change) == 2


def test_a_turn_speed_is_only_for_a_turn_and_in_range():
    with pytest.raises(FieldError, match='only for kind = "turn"'):
        ManeuverSpec(kind="lane_change", edge="E", pos_m=10.0, turn_speed_mps=5.0)
    with pytest.raises(FieldError, match=r"\[1, 30\]"):
        ManeuverSpec(turn_speed_mps=0.5)


def test_the_turn_speed_limits_the_egos_junction_lanes_and_it_slows_before_them(simulator):
    right = candidate_scenario(load_scenario("right_turn"), Candidate("cruise", None))  # the network's own
    assert junction_lanes(right.network, right.ego_edges, right.turn_junction) == (":C_6_0",)
    left = load_scenario("left_turn")
    assert len(junction_lanes(left.network, left.ego_edges, left.turn_junction)) == 2  # with its internal junction
    assert turn_lane_speeds(right) == ()
    capped = candidate_scenario(right, Candidate("cruise", 5.0))
    assert turn_lane_speeds(capped) == ((":C_6_0", 5.0),)
    free = record_reference(simulator, right, 7.0, 17.5, 0.01)
    slow = record_reference(simulator, capped, 7.0, 17.5, 0.01)
    k0, k1 = slow.maneuver_start_step, slow.maneuver_end_step
    assert slow.speed_mps[k0:k1].max() <= 5.0 + 1e-9  # on the junction at most the limit
    assert slow.speed_mps[k0] == pytest.approx(5.0, abs=0.05)  # already down to it as the turn begins
    assert free.speed_mps[free.maneuver_start_step] > 7.0  # the network's own limit is higher
    assert slow.lateral_acceleration_mps2().max() < MAX_LATERAL_MPS2 < free.lateral_acceleration_mps2().max()
    assert slow.maneuver_end_s - slow.maneuver_start_s > free.maneuver_end_s - free.maneuver_start_s


def test_from_rest_the_maneuver_starts_five_seconds_in(simulator):
    sc = candidate_scenario(load_scenario("right_turn"), Candidate("from_rest", 6.0))
    pos, ref = _from_rest_start(simulator, sc, 0.01)
    assert ref.speed_mps[0] == 0.0 and pos > 0.0
    assert abs(ref.maneuver_start_s - PAPER_STRAIGHT_S) <= FROM_REST_TOLERANCE_S
    builtin = load_scenario("right_turn").spec.maneuver
    assert dataclasses.replace(sc.spec.maneuver, turn_speed_mps=None) == dataclasses.replace(
        builtin, turn_speed_mps=None
    )


@pytest.mark.parametrize("args, message", [(["--seed", "2026"], "evaluation seed"), (["--draws", "0"], "--draws")])
def test_the_command_refuses_the_evaluation_seed_in_one_line(tmp_path, capsys, args, message):
    from lavqa_sumo.calibrate_speeds import main

    assert main([*args, "--out", str(tmp_path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m lavqa_sumo.calibrate_speeds: error: ")
    assert message in lines[0] and not list(tmp_path.iterdir())

"""Questions from templates, answers parsed into commands, and the planner's outdated/infeasible checks."""

import pytest

from lavqa_sumo.decision.vqa import Answer, ParseError, check_answer, describe_vehicle, make_question, parse_answer


@pytest.mark.parametrize(
    "vclass, color, expected",
    [
        ("passenger", "220,30,30", "red car"),
        ("passenger", "0,110,255", "blue car"),
        ("bus", "yellow", "yellow bus"),
        ("bicycle", "0.1,0.6,0.2", "green cyclist"),
        ("truck", None, "truck"),
        ("spaceship", "white", "white vehicle"),
        ("passenger", "not a colour", "car"),
    ],
)
def test_vehicles_are_named_from_class_and_colour(vclass, color, expected):
    assert describe_vehicle(vclass, color) == expected


def test_questions_follow_the_papers_table():
    q = make_question("merge", "red car", 1, 520, "obstacle")
    assert q.text == "Is it safe to merge in front of the oncoming red car?" and q.answers == ("proceed", "yield")
    assert make_question("left_turn", "red car", 2, 0).answers == ("go", "wait")
    assert make_question("right_turn", "red car", 3, 0).answers == ("turn", "yield")
    assert make_question("roundabout", "red car", 4, 0).text.endswith("before the red car?")


@pytest.mark.parametrize(
    "text, kind",
    [
        ("Proceed", "go"),
        ("yield", "stop"),
        ("  WAIT. ", "stop"),
        ("Yes, go ahead", "go"),
        ("no", "stop"),
        ("Hold", "stop"),
        ("turn", "go"),
        ("Merge now", "go"),
        ("stop!", "stop"),
        ("don't", "stop"),
    ],
)
def test_table_words_and_synonyms_parse_case_insensitively(text, kind):
    q = make_question("merge", "red car", 7, 0)
    a = parse_answer(text, q)
    assert a.kind == kind and a.question_id == 7


@pytest.mark.parametrize("text", ["(12.5, -3)", "waypoint 12.5 -3", "wp [12.5,-3]"])
def test_waypoint_answers(text):
    a = parse_answer(text, make_question("merge", "red car", 1, 0))
    assert a.kind == "waypoint" and a.waypoint == (12.5, -3.0)


@pytest.mark.parametrize(
    "text, reason",
    [
        ("", "empty"),
        ("   ", "empty"),
        ("maybe later", "not an answer"),
        ("go, no wait", "ambiguous"),
        (None, "empty"),
    ],
)
def test_anything_else_is_a_parse_error_not_a_crash(text, reason):
    with pytest.raises(ParseError, match=reason):
        parse_answer(text, make_question("left_turn", "red car", 1, 0))


def test_outdated_and_infeasible_answers_are_rejected_with_the_reason():
    go, stop = Answer(3, "go", "proceed"), Answer(3, "stop", "yield")
    ok = dict(current_question_id=3, ego_s_m=40.0, ego_v_mps=15.0, conflict_s_m=90.0, emergency_decel_mps2=9.0)
    assert check_answer(go, **ok) is None and check_answer(stop, **ok) is None
    assert check_answer(go, **{**ok, "current_question_id": 4}).startswith("outdated: answers question 3")
    # 15 m/s, 10 m to the conflict: needs 11.25 m/s^2 > 9
    assert "needs 11.2 m/s^2 > 9.0" in check_answer(stop, **{**ok, "ego_s_m": 80.0})
    assert "already in the conflict area" in check_answer(stop, **{**ok, "ego_s_m": 95.0})
    wp = Answer(3, "waypoint", "waypoint", (1.0, 2.0))
    assert check_answer(wp, **ok, waypoint_s_m=30.0).startswith("outdated: waypoint")
    assert check_answer(wp, **ok, waypoint_s_m=60.0) is None

"""Scenario files: the built-ins load, and every kind of bad input is one clear InputError."""

import pytest
from conftest import MERGE_SCENARIO

from lavqa_sumo.core.config import InputError
from lavqa_sumo.scenario.load import BUILTIN_SCENARIOS, load_scenario

MERGE = MERGE_SCENARIO


def write(d, text, name="s.toml"):
    p = d / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtins_load(name):
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.network.is_file() and sc.routes.is_file()
    assert sc.ego_type.length_m > 0 and sc.obstacle_type.emergency_decel_mps2 >= sc.obstacle_type.decel_mps2


def test_user_file_with_relative_paths(scenario_dir):
    sc = load_scenario(write(scenario_dir, MERGE))
    assert sc.name == "my_merge"
    assert sc.ego_edges == ("WE",) and sc.obstacle_edges == ("EW",)  # default route ids "ego" / "obstacle"
    assert sc.network == (scenario_dir / "merge.net.xml").resolve()
    assert sc.spec.obstacle.depart_time_s.low == 0.0  # default kept


@pytest.mark.parametrize(
    "change, expected",
    [
        (("[ego]", "[ego]\ncolour = 'red'"), "ego.colour: unknown key"),
        (('name = "my_merge"', 'name = "my_merge"\nlatency = 3'), "latency: unknown key"),
        (
            ("depart_speed_mps = [16.0, 16.67]", "depart_speed_mps = [16.67, 12.0]"),
            "ego.depart_speed_mps: low 16.67 > high 12.0",
        ),
        (
            ("depart_speed_mps = [16.0, 16.67]", "depart_speed_mps = 'fast'"),
            "ego.depart_speed_mps: expected [low, high] or a number",
        ),
        (
            ("depart_speed_mps = [16.0, 16.67]", "depart_speed_mps = [16.0, 40.0]"),
            "ego.depart_speed_mps: 40.0 is above the speed limit",
        ),
        (("speed_mps = [11.0, 15.0]", "speed_mps = [-1.0, 15.0]"), "obstacle.speed_mps: must be > 0"),
        (
            ("depart_pos_m = [95.0, 155.0]", "depart_pos_m = [95.0, 155.0]\narrival_gap_s = 1"),
            "obstacle.arrival_gap_s: replaces depart_pos_m and depart_time_s",
        ),
        (
            ("depart_pos_m = [95.0, 155.0]", "arrival_gap_s = [0.0, 99.0]"),
            "obstacle.arrival_gap_s: must be within [-60, 60] s",
        ),
        (
            ("depart_pos_m = [95.0, 155.0]", "depart_pos_m = [95.0, 455.0]"),
            "obstacle.depart_pos_m: 455.0 is beyond the end of edge 'EW'",
        ),
        (('kind = "lane_change"', 'kind = "u_turn"'), "maneuver.kind: must be one of lane_change, turn"),
        (("pos_m = 100.0", "pos_m = 900.0"), "maneuver.pos_m: 900.0 is beyond the end of edge 'WE'"),
        (('edge = "WE"', 'edge = "EW"'), "maneuver.edge: 'EW' is not on the ego's route"),
        (("[ego]", "[ego]\ntype = 'truck'"), "ego.type: vType 'truck' not in merge.rou.xml"),
        (("[ego]", "[ego]\nroute = 'nowhere'"), "ego.route: route 'nowhere' not in merge.rou.xml"),
        (("[ego]", "[ego]\nedges = ['WE', 'XX']"), "ego: edge 'XX' is not in network merge.net.xml"),
        (("[ego]", "[ego]\nedges = ['WE', 'EW']"), "ego: edge 'EW' does not follow 'WE'"),
        (('network = "merge.net.xml"', 'network = "missing.net.xml"'), "network: file not found"),
        (('name = "my_merge"\n', ""), "name: required key is missing"),
        (("[maneuver]", "[maneuver]\nduration_s = 0"), "maneuver.duration_s: must be in (0, 30]"),
        (
            ("[maneuver]", "[perception]\nposition_sd_m = -1.0\n[maneuver]"),
            "perception.position_sd_m: must be in (0, 10]",
        ),
        (("[maneuver]", "[tracking]\nyaw_accel_sd = 1.0\n[maneuver]"), "tracking.yaw_accel_sd: unknown key"),
        (("[maneuver]", "[prediction]\nlookahead_s = 0\n[maneuver]"), "prediction.lookahead_s: must be in (0, 30]"),
    ],
)
def test_bad_scenario_is_one_clear_line(scenario_dir, change, expected):
    old, new = change
    assert old in MERGE
    path = write(scenario_dir, MERGE.replace(old, new, 1))
    with pytest.raises(InputError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(path.resolve())) or msg.startswith(str(path))
    assert expected in msg


def test_invalid_toml_names_the_file(scenario_dir):
    path = write(scenario_dir, "name = \n")
    with pytest.raises(InputError, match=r"s\.toml: invalid TOML"):
        load_scenario(path)


def test_truncated_network_is_reported_with_its_line(scenario_dir):
    net = scenario_dir / "merge.net.xml"
    text = net.read_text()
    net.write_text(text[: len(text) // 2])
    with pytest.raises(InputError, match=r"merge\.net\.xml: line \d+, column \d+: malformed XML"):
        load_scenario(write(scenario_dir, MERGE))


def test_unknown_name_and_missing_file():
    with pytest.raises(InputError, match="unknown scenario"):
        load_scenario("roundabout")
    with pytest.raises(InputError, match="scenario file not found"):
        load_scenario("no/such/file.toml")

"""Unit tests of racecar/grading: the suite file (validation, the cases as scenarios), the scores
(pure), the report, the flags that choose the follower, and `racecar new follower`."""
from __future__ import annotations

import argparse

import pytest

from racecar import cli
from racecar.grading import command, scoring
from racecar.grading.run import BUILTIN, COMMAND, EXTERNAL
from racecar.grading.suite import PACKAGED, SuiteError, load_suite
from runtime.params import CarParams, load
from schemas import VehicleState

CASE = """\
  - name: {name}
    part: {part}
    map: {map}
    start: {{x: 1.5, y: 1.0, yaw: 0.0}}
    side: -1
    speed: 2.0
    desired_distance: 1.0
    {end}
    time_limit: 10
"""


def suite_file(tmp_path, *cases: dict, head: str = "name: test\ncases:\n") -> str:
    text = head + "".join(CASE.format(**{"part": "wall", "map": "builtin:corridor",
                                         "end": "end: {x: 7.0, y: 1.0, radius: 1.0}", **c}) for c in cases)
    path = tmp_path / "suite.yaml"
    path.write_text(text)
    return path


# ---------------------------------------------------------------- the suite
def test_the_packaged_suite_covers_what_it_promises():
    suite = load_suite()
    cases = suite.cases
    wall = [c for c in cases if c.part == "wall"]
    safety = [c for c in cases if c.part == "safety"]
    assert {c.side for c in wall} == {-1, 1}
    assert {c.speed for c in wall} == {1.0, 2.0, 3.0}
    assert len({c.desired_distance for c in wall}) == 2
    assert {c.map for c in wall} >= {"builtin:corridor", "builtin:u_course", "builtin:dead_end"}
    assert len({c.speed for c in safety}) >= 3 and all(c.obstacles and c.end is None for c in safety)
    car = load(CarParams)
    for c in safety:  # each cone where the seed's Table 2 puts it: speed reached, 3 m at speed, 2.5 m more
        assert c.obstacles[0].x == pytest.approx(c.speed ** 2 / (2 * car.max_acceleration) + 5.5, abs=0.01)


def test_a_case_becomes_its_scenario_and_the_safety_cases_leave_the_stop_to_safety():
    suite = load_suite()
    wall, cone = suite.select(["corners_left_2mps", "cone_2mps"])
    scenario = suite.scenario(wall)
    assert scenario.follower.side == wall.side and scenario.follower.velocity == wall.speed
    assert scenario.follower.pursuit.obstacle_braking  # the packaged follower, as it is
    assert scenario.scenario.end == wall.end and scenario.map_spec == "builtin:u_course"
    assert not suite.scenario(cone).follower.pursuit.obstacle_braking
    assert suite.scenario(cone).scenario.obstacles == cone.obstacles


def test_cases_are_selected_by_name_in_the_suite_s_order_and_an_unknown_one_is_named():
    suite = load_suite()
    assert [c.name for c in suite.select(["cone_2mps", "straight_left_2mps"])] == ["straight_left_2mps", "cone_2mps"]
    with pytest.raises(SuiteError, match="no case nope"):
        suite.select(["nope"])


@pytest.mark.parametrize("case, message", [
    ({"name": "a", "part": "drift"}, "cases.0.part: Input should be 'wall' or 'safety'"),
    ({"name": "a b"}, "cases.0.name: String should match pattern"),
    ({"name": "a", "end": ""}, "a wall case needs an end zone"),
    ({"name": "a", "map": "builtin:nowhere"}, "cases.0 (a): map: unknown built-in course 'nowhere'"),
    ({"name": "a", "map": "missing.yaml"}, "cases.0 (a): map: no map file at"),
])
def test_a_bad_suite_file_is_refused_in_one_line_naming_the_field(tmp_path, case, message):
    with pytest.raises(SuiteError, match=message.replace("(", r"\(").replace(")", r"\)")) as caught:
        load_suite(suite_file(tmp_path, case))
    assert "\n" not in str(caught.value) and str(caught.value).startswith("suite.yaml: ")


def test_case_names_are_unique_and_a_missing_file_is_named(tmp_path):
    with pytest.raises(SuiteError, match="case names must be unique: a"):
        load_suite(suite_file(tmp_path, {"name": "a"}, {"name": "a"}))
    with pytest.raises(SuiteError, match="nowhere.yaml"):
        load_suite(tmp_path / "nowhere.yaml")
    assert load_suite(PACKAGED).path == PACKAGED


# ---------------------------------------------------------------- the scores
@pytest.mark.parametrize("loss, collided, reached, stuck, expected", [
    (0.0, False, True, 0.0, 100.0),
    (0.1, False, True, 0.0, 50.0),  # ALPHA halves the score at 0.1 m
    (0.1, False, True, 5.0, 25.0),  # stuck half the run: half the score
    (0.0, True, True, 0.0, 0.0),
    (0.0, False, False, 0.0, 0.0),
    (None, False, True, 0.0, 0.0),
])
def test_a_wall_case_s_score(loss, collided, reached, stuck, expected):
    assert scoring.wall_score(loss, collided, reached, stuck, 10.0) == expected


@pytest.mark.parametrize("collided, gap, expected", [
    (False, 0.3, 100.0), (False, 0.2, 100.0), (False, 0.4, 100.0),  # the seed's target, 0.3 +- 0.1 m
    (False, 0.1, 50.0), (False, 0.0, 0.0),  # closer: less and less margin
    (False, 0.9, 50.0), (False, 1.4, 0.0), (False, 3.0, 0.0),  # 1 m short of the band scores nothing
    (True, 0.3, 0.0), (False, None, 0.0),  # a contact, or no stop
])
def test_a_safety_case_s_score(collided, gap, expected):
    assert scoring.safety_score(collided, gap) == expected


def state(t: float, distance: float, speed: float = 1.0, **kw) -> VehicleState:
    return VehicleState(stamp=t, x=distance, y=0.0, yaw=0.0, speed=speed, steering_angle=0.0, collided=False,
                        distance_driven=distance, **kw)


def test_stuck_time_counts_the_seconds_without_0_1_m_of_progress_in_the_last_5():
    moving = [state(0.1 * i, 0.1 * i) for i in range(100)]  # 1 m/s for 10 s
    assert scoring.stuck_time(moving) == 0.0
    parked = moving[:50] + [state(5.0 + 0.1 * i, 4.9, speed=0.0) for i in range(1, 101)]  # at 4.9 m, 5 s to 15 s
    # stuck once the last 5 s hold less than 0.1 m: from 9.8 s (4.9 m, 4.8 m five seconds before) to 15 s
    assert scoring.stuck_time(parked) == pytest.approx(5.2, abs=0.1 + 1e-9)  # to a sample's 0.1 s


def test_the_stopped_gap_is_the_clearance_at_rest_and_none_while_moving_or_after_a_contact():
    at_rest = [state(0.0, 0.0, obstacle_clearance=1.0), state(1.0, 1.0, speed=0.0, obstacle_clearance=0.28)]
    assert scoring.stopped_gap(at_rest) == 0.28
    assert scoring.stopped_gap([state(0.0, 0.0, obstacle_clearance=0.5)]) is None
    hit = state(1.0, 1.0, speed=0.0, obstacle_clearance=0.0).model_copy(update={"collided": True})
    assert scoring.stopped_gap([at_rest[0], hit]) is None


def result(name: str, part: str, score: float) -> scoring.CaseResult:
    return scoring.CaseResult(name, part, -1, 2.0, 1.0, score, 0.01, 0.02, False, 0.0, True if part == "wall" else None,
                              0.3 if part == "safety" else None, 10.0, 20.0, 0, "0" * 64)


def test_the_summary_is_each_part_s_mean_and_the_mean_of_every_case():
    results = [result("a", "wall", 80.0), result("b", "wall", 40.0), result("c", "safety", 100.0)]
    assert scoring.summary(results) == {"wall": 60.0, "safety": 100.0, "overall": 73.3}


def test_the_report_is_a_table_of_the_cases_and_the_overall_score():
    results = [result("a", "wall", 80.0), result("c", "safety", 100.0)]
    text = command.report(results, scoring.summary(results), "the template")
    lines = text.splitlines()
    assert lines[0] == "follower: the template"
    rows = [line for line in lines if line.startswith("| a ") or line.startswith("| c ")]
    assert rows[0].endswith("| 80.0 |") and "| 0.0200 | 0.0100 |" in rows[0]
    assert rows[1].endswith("| 100.0 |") and "| - | - |" in rows[1]  # a safety case's losses are not the follower's
    assert "score: 90.0 of 100 (wall 80.0, safety 100.0" in text


# ---------------------------------------------------------------- the command's flags
def grade_args(*argv: str) -> argparse.Namespace:
    return cli.build_parser().parse_args(["grade", *argv])


def test_the_flags_choose_whose_follower_drives():
    assert command.follower_spec(grade_args()).kind == BUILTIN
    assert command.follower_spec(grade_args("--controller", "seed")).params.controller == "seed"
    spec = command.follower_spec(grade_args("--follower-cmd", "python 'my follower.py'"))
    assert spec.kind == COMMAND and spec.command == ("python", "my follower.py") and spec.params is None
    assert command.follower_spec(grade_args("--follower", "external")).kind == EXTERNAL


@pytest.mark.parametrize("argv, message", [
    (("--follower", "external", "--follower-cmd", "x"), "not with --follower external"),
    (("--follower-cmd", "x", "--controller", "seed"), "set the stack's own follower"),
    (("--follower-cmd", " "), "an empty command"),
    (("--wait", "0"), "--wait"),
])
def test_flags_that_do_not_go_together_are_refused(argv, message):
    with pytest.raises(ValueError, match=message):
        command.follower_spec(grade_args(*argv))


def test_bad_input_exits_2_with_one_line_before_anything_starts(tmp_path, capsys):
    bad = suite_file(tmp_path, {"name": "a", "part": "drift"})
    assert cli.main(["grade", "--suite", str(bad)]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    assert cli.main(["grade", "--cases", "nope"]) == 2
    assert cli.main(["grade", "--safety-params", str(tmp_path / "none.yaml")]) == 2


def test_list_names_every_case(capsys):
    assert cli.main(["grade", "--list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == [c.name for c in load_suite().cases]


# ---------------------------------------------------------------- racecar new follower
@pytest.mark.parametrize("language, files", [
    ("python", {"follower.py", "wire.py", "test_follower.py"}),
    ("javascript", {"follower.js", "test_follower.js", "bridge.py", "wire.py"}),
])
def test_new_follower_copies_the_template_and_says_what_next(tmp_path, capsys, language, files):
    target = tmp_path / "mine"
    assert cli.main(["new", "follower", str(target), "--language", language]) == 0
    assert {p.name for p in target.iterdir()} == files
    out = capsys.readouterr().out
    assert "racecar grade --follower-cmd" in out and f"cd {target}" in out
    assert (target / "wire.py").read_text() == (command.HERE / "template" / "wire.py").read_text()


def test_new_follower_refuses_a_directory_that_is_not_empty(tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "follower.py").write_text("# mine\n")
    assert cli.main(["new", "follower", str(tmp_path / "mine")]) == 2
    assert "not an empty directory" in capsys.readouterr().err
    assert (tmp_path / "mine" / "follower.py").read_text() == "# mine\n"  # left as it was


def test_the_grading_page_s_suite_table_is_the_packaged_suite():
    page = (PACKAGED.parents[2] / "docs" / "experiments" / "grading.md").read_text()
    block = page[page.index("<!-- grading: suite -->"):].split("\n\n", 1)[0]
    rows = [line.split(" | ") for line in block.splitlines() if line.startswith("| `")]
    wall = {-1: "right", 1: "left"}
    expected = [[f"| `{c.name}`", c.part, c.map.split(":", 1)[1], wall[c.side], f"{c.speed:g}",
                 f"{c.desired_distance:g}", f"{c.about} |"] for c in load_suite().cases]
    assert rows == expected, "docs/experiments/grading.md's suite table and racecar/grading/suite.yaml differ"

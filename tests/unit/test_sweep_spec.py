"""Sweep specs (racecar/sweep/spec.py) and the pure parts of a trial (racecar/sweep/trial.py): a bad spec
is refused naming the file and the field before any trial starts, a trial's parameters land in the
service's parameter model validated whole, and its objective adds the penalties."""
from __future__ import annotations

from pathlib import Path

import pytest

from racecar.sweep import plots
from racecar.sweep.plots import defaults_row, error_by_speed
from racecar.sweep.results import best, table, write_best
from racecar.sweep.spec import SweepError, apply, load_spec, split
from racecar.sweep.trial import objective, runs, trial_key
from runtime.params import SafetyParams, WallFollowerParams, load

ROOT = Path(__file__).resolve().parents[2]
GOOD = """
scenarios: {files: [SCENARIO], velocities: [3.0, 4.0]}
parameters:
  wall_follower.pursuit.lookahead_min: {values: [0.45, 0.56]}
  safety.predictive.margin: {values: [0.2, 0.3]}
objective: {metric: mean_abs_error_m}
"""


def spec(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text.replace("SCENARIO", str(ROOT / "scenarios" / "u_course_right.yaml")))
    return path


def test_the_example_specs_load(tmp_path):
    for path in (ROOT / "sweeps").glob("*.yaml"):
        loaded = load_spec(path)
        assert runs(loaded, tmp_path / path.stem), path.name


def test_a_grid_is_every_combination_and_a_trial_runs_each_file_at_each_speed(tmp_path):
    loaded = load_spec(spec(tmp_path, GOOD))
    assert len(loaded.grid()) == 4
    assert {"wall_follower.pursuit.lookahead_min": 0.45, "safety.predictive.margin": 0.3} in loaded.grid()
    assert [(r.file.stem, r.velocity) for r in runs(loaded)] == [("u_course_right", 3.0), ("u_course_right", 4.0)]


def test_the_buildings_suite_as_a_specs_scenarios_is_both_walls_of_each_map_at_each_speed(tmp_path):
    text = GOOD.replace("{files: [SCENARIO], velocities: [3.0, 4.0]}",
                        "{buildings: {maps: [levine, floor_1]}, velocities: [3.0, 4.0]}")
    trial = runs(load_spec(spec(tmp_path, text)), tmp_path / "floors")
    assert [r.tag for r in trial] == ["levine_left@3", "levine_left@4", "levine_right@3", "levine_right@4",
                                      "floor_1_left@3", "floor_1_left@4", "floor_1_right@3", "floor_1_right@4"]
    assert (tmp_path / "floors" / "floor_1.yaml").exists()  # the generated floor, written where the trial runs
    everything = runs(load_spec(spec(tmp_path, text.replace("maps: [levine, floor_1]", ""))), tmp_path / "all")
    assert len(everything) == 2 * 2 * 5  # all five maps, both walls, both speeds


@pytest.mark.parametrize("change, message", [
    (("wall_follower.pursuit.lookahead_min", "wall_follower.pursuit.lookahed_min"), "no such parameter"),
    (("wall_follower.pursuit.lookahead_min", "planner.lookahead"), "wall_follower.NAME or safety.NAME"),
    (("{values: [0.2, 0.3]}", "{values: [-1.0]}"), "safety.predictive.margin = -1.0"),
    (("{values: [0.2, 0.3]}", "{range: [0.2, 0.3]}"), "search: grid needs values"),
    (("{values: [0.2, 0.3]}", "{range: [0.3, 0.2]}"), "must be below high"),
    (("mean_abs_error_m", "happiness"), "objective.metric"),
    (("files: [SCENARIO]", "files: [nowhere.yaml]"), "scenarios.files"),
    (("files: [SCENARIO]", "files: []"), "buildings suite"),
    (("files: [SCENARIO]", "buildings: {maps: [atlantis]}"), "atlantis not in the buildings suite"),
    (("files: [SCENARIO], velocities: [3.0, 4.0]", "buildings: {}"), "needs velocities"),
    (("velocities: [3.0, 4.0]", "velocities: [3.0, -4.0]"), "scenarios.velocities"),
])
def test_a_bad_spec_is_refused_naming_the_field(tmp_path, change, message):
    with pytest.raises(SweepError, match=message) as caught:
        load_spec(spec(tmp_path, GOOD.replace(*change)))
    assert "spec.yaml" in str(caught.value)


def test_a_trials_parameters_are_set_in_the_services_model_and_validated_whole():
    params = apply("wall_follower", load(WallFollowerParams), {"pursuit.lookahead_min": 0.7, "velocity": 3.0})
    assert params.pursuit.lookahead_min == 0.7 and params.velocity == 3.0
    assert split({"wall_follower.pursuit.x": 1, "safety.predictive.margin": 2}) == {
        "wall_follower": {"pursuit.x": 1}, "safety": {"predictive.margin": 2}}
    with pytest.raises(KeyError):
        apply("wall_follower", load(WallFollowerParams), {"pursuit": 1.0})  # a section, not a parameter


def test_the_objective_adds_a_penalty_per_collided_or_stuck_run_and_keys_name_the_parameters(tmp_path):
    loaded = load_spec(spec(tmp_path, GOOD))
    clean = {"mean_abs_error_m": 0.05, "collided": False, "stuck": False}
    assert objective(loaded, [clean, clean]) == pytest.approx(0.05)
    assert objective(loaded, [clean, {**clean, "collided": True}]) == pytest.approx(0.05 + 0.5)
    assert objective(loaded, [clean, {**clean, "mean_abs_error_m": None}]) == pytest.approx((0.05 + 2.0) / 2)
    assert trial_key({"a": 1, "b": 2}) == trial_key({"b": 2, "a": 1}) != trial_key({"a": 1, "b": 3})


def test_the_best_trial_is_written_as_a_ready_parameter_file(tmp_path):
    loaded = load_spec(spec(tmp_path, GOOD))
    rows = [{"trial": t, "wall_follower.pursuit.lookahead_min": a, "safety.predictive.margin": m, "objective": o}
            for t, a, m, o in (("b", 0.45, 0.3, 0.04), ("a", 0.56, 0.2, 0.04), ("c", 0.45, 0.2, 0.09))]
    top = best(loaded, rows)
    assert top["trial"] == "a"  # a tie goes to the smaller key: the same rows, the same answer
    written = write_best(loaded, top, tmp_path / "best")
    assert sorted(p.name for p in written) == ["safety.yaml", "wall_follower.yaml"]
    assert load(WallFollowerParams, tmp_path / "best" / "wall_follower.yaml").pursuit.lookahead_min == 0.56


def test_racecar_sweep_refuses_a_bad_spec_by_name_before_starting_ray(tmp_path, capsys):
    from racecar.cli import main
    bad = GOOD.replace("safety.predictive.margin", "safety.predictive.marg")
    assert main(["sweep", str(spec(tmp_path, bad))]) == 2
    assert "spec.yaml: parameters: safety.predictive.marg: no such parameter" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "missing.yaml")]) == 2


def test_the_plots_show_each_parameter_the_surface_and_error_against_speed_beside_the_defaults(tmp_path):
    today = load(SafetyParams).predictive.margin
    loaded = load_spec(spec(tmp_path, GOOD.replace("[0.2, 0.3]", f"[0.2, {today}]")))  # and lookahead_min 0.56
    rows = [{"trial": f"t{i}", "wall_follower.pursuit.lookahead_min": a, "safety.predictive.margin": m,
             "objective": 0.05 + i / 100,
             "u_course_right@3:mean_abs_error_m": 0.04 + i / 100, "u_course_right@4:mean_abs_error_m": 0.06 + i / 100}
            for i, (a, m) in enumerate([(0.45, 0.2), (0.45, today), (0.56, 0.2), (0.56, today)])]
    assert defaults_row(loaded, rows)["trial"] == "t3"
    assert error_by_speed(rows[0]) == {3.0: [0.04], 4.0: [0.06]}
    written = plots.plot(loaded, rows, best(loaded, rows), tmp_path)
    assert [p.name for p in written] == ["objective.png", "surface.png", "error_vs_speed.png"]
    assert all(p.stat().st_size > 10_000 for p in written)


def test_a_table_of_many_runs_sums_them_up_per_speed(tmp_path):
    loaded = load_spec(spec(tmp_path, GOOD))
    runs = [f"route_{i}@{v}" for i in range(3) for v in (3, 4)]
    row = {"trial": "t", "wall_follower.pursuit.lookahead_min": 0.45, "safety.predictive.margin": 0.2,
           "objective": 0.05,
           **{f"{r}:mean_abs_error_m": 0.01 * (i + 1) for i, r in enumerate(runs)},
           **{f"{r}:collided": r == "route_1@4" for r in runs}, **{f"{r}:stuck": False for r in runs},
           **{f"{r}:safety_stops": 2 for r in runs}}
    text = table(loaded, [row])
    assert "| lookahead_min | margin |" in text and "at 3 m/s: mean / worst" in text
    assert "| 0.0300 / 0.0500 | 0.0400 / 0.0600 | 1 of 6 | 0 of 6 | 12 |" in text  # runs 1,3,5 at 3; 2,4,6 at 4

"""`racecar up --car NAME --ros2 LAYOUT`: the stack it would start (no process started here)."""
from __future__ import annotations

import argparse

import yaml

from racecar.cli import main, spec_from_args
from runtime.params import CarParams, LidarParams, load, load_car


def up_args(tmp_path, *argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    from racecar.cli import _add_up

    _add_up(sub)
    return parser.parse_args(["up", f"--log-dir={tmp_path}", *argv])


def flag_value(args: list[str], name: str) -> str:
    return next(a.split("=", 1)[1] for a in args if a.startswith(f"--{name}="))


def test_ros2_runs_the_bridge_in_the_sims_place_with_the_cars_figures(tmp_path):
    spec, _ = spec_from_args(up_args(tmp_path, "--car=f1tenth", "--ros2=rmw_zenoh"))
    assert spec.services == ("perception", "wall_follower", "safety", "mux", "ros2_bridge")
    assert spec.args["ros2_bridge"] == ["--car=f1tenth", "--layout=rmw_zenoh"]
    f1 = load_car("f1tenth")
    for service in ("perception", "wall_follower", "safety"):
        assert load(CarParams, flag_value(spec.args[service], "car-params")) == f1.car
    assert load(LidarParams, flag_value(spec.args["safety"], "lidar-params")) == f1.lidar
    assert yaml.safe_load((tmp_path / "car_params.yaml").read_text())["wheelbase"] == f1.car.wheelbase


def test_a_car_without_ros2_drives_the_sim_with_its_figures(tmp_path):
    spec, _ = spec_from_args(up_args(tmp_path, "--car=mit_racecar"))
    assert "sim" in spec.services and "ros2_bridge" not in spec.services
    assert load(CarParams, flag_value(spec.args["sim"], "car-params")) == load_car("mit_racecar").car


def test_ros2_refuses_a_duration_and_an_unknown_car(tmp_path, capsys):
    assert main(["up", "--ros2=bridge", "--sim-duration=5", f"--log-dir={tmp_path}"]) == 2
    assert main(["up", "--car=no_such_car", f"--log-dir={tmp_path}"]) == 2
    assert "no_such_car" in capsys.readouterr().err

import math

import numpy as np
import pytest

from toponav.errors import InvalidParameterError, MapFormatError, UnknownNameError
from toponav.robot import SonarSpec, load_robot, robot_profile_names


def test_khepera_profile_matches_webots_model():
    robot = load_robot("khepera")
    assert robot.body_radius_m == pytest.approx(0.0285)
    assert robot.max_speed_mps == pytest.approx(0.075)
    assert robot.sonar.count == 24
    assert robot.sonar.range_m == pytest.approx(0.15)


def test_builtin_profiles_listed():
    assert {"khepera", "turtlebot"} <= set(robot_profile_names())


def test_sonar_angles_are_evenly_spaced():
    angles = SonarSpec(count=24).angles_rad()
    np.testing.assert_allclose(np.diff(angles), 2 * math.pi / 24)


def test_unknown_profile_suggests_close_name():
    with pytest.raises(UnknownNameError, match="did you mean 'khepera'"):
        load_robot("kepera")


def test_user_profile_from_file(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text(
        "body_radius_m: 0.1\nwheel_radius_m: 0.02\naxle_length_m: 0.15\n"
        "max_wheel_speed_radps: 5\nsonar: {count: 8, range_m: 1.0}\n"
    )
    robot = load_robot(path)
    assert robot.name == "mine"
    assert robot.sonar.count == 8
    assert robot.max_speed_mps == pytest.approx(0.1)


def test_user_profile_missing_key(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("body_radius_m: 0.1\n")
    with pytest.raises(MapFormatError, match="missing robot keys"):
        load_robot(path)


def test_negative_radius_named(tmp_path):
    path = tmp_path / "neg.yaml"
    path.write_text(
        "body_radius_m: -0.1\nwheel_radius_m: 0.02\naxle_length_m: 0.15\nmax_wheel_speed_radps: 5\n"
    )
    with pytest.raises(InvalidParameterError, match="body_radius_m"):
        load_robot(path)

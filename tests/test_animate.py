"""The exploration GIF: frames, sonar cones, and the plan drawn for each planner."""

from __future__ import annotations

import math
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from toponav.cli import main
from toponav.errors import InvalidParameterError
from toponav.experiment.episode import EpisodeConfig, run_episode
from toponav.plot.animate import select_frames, sonar_wedges, write_episode_animation
from toponav.robot import load_robot
from toponav.types import Pose

TINY = str(Path(__file__).parent / "data" / "tiny_two_rooms.yaml")


def test_select_frames_keeps_ends_and_limit():
    assert list(select_frames(5, 10)) == [0, 1, 2, 3, 4]
    picked = select_frames(1000, 50)
    assert picked[0] == 0
    assert picked[-1] == 999
    assert len(picked) <= 50
    assert np.all(np.diff(picked) > 0)
    with pytest.raises(InvalidParameterError, match="max_frames"):
        select_frames(10, 1)


def test_sonar_wedges_start_on_the_rim_and_reach_the_echo():
    robot = load_robot("khepera")
    ranges = np.full(robot.sonar.count, 0.05)
    ranges[0] = 0.12
    wedges = sonar_wedges(Pose(1.0, 2.0, math.pi / 2), ranges, robot)
    assert len(wedges) == robot.sonar.count
    first = wedges[0]  # sonar 0 looks along the heading (+y here)
    assert first.center == pytest.approx((1.0, 2.0 + robot.body_radius_m))
    assert first.r == pytest.approx(0.12)
    assert first.theta2 - first.theta1 == pytest.approx(math.degrees(robot.sonar.aperture_rad))


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["topological", "frontier"])
def test_gif_of_a_short_run(tmp_path, planner):
    config = EpisodeConfig(world=TINY, planner=planner, seed=1, max_sim_time_s=8.0)
    result = run_episode(config, record_trace=True, frame_interval_s=1.0)
    path = write_episode_animation(result, tmp_path / "run.gif", max_frames=6)
    frames = imageio.mimread(path)
    assert 2 <= len(frames) <= 6
    assert frames[0].shape[2] in (3, 4)
    # The robot moves and the map grows: successive frames differ.
    assert not np.array_equal(frames[0], frames[-1])
    bare = run_episode(config)
    with pytest.raises(InvalidParameterError, match="record_trace"):
        write_episode_animation(bare, tmp_path / "x.gif")


@pytest.mark.slow
def test_toponav_run_animate_writes_the_gif(tmp_path):
    out = tmp_path / "run"
    args = ["run", "--world", TINY, "--planner", "value-iteration", "--max-sim-time", "6",
            "--quiet", "--out", str(out)]  # fmt: skip
    assert main([*args, "--animate"]) == 0
    frames = imageio.mimread(out / "exploration.gif")
    assert len(frames) >= 2
    assert main([*args, "--animate", "custom.gif"]) == 0
    assert (out / "custom.gif").stat().st_size > 0

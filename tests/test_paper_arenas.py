"""The acceptance runs of issues 4 and 6: every paper arena, seeds 0-4, both paper planners.

Each run must end ``complete`` (the explorer's own verdict), with at least 99 % of the
reachable free area seen (judged against the ground truth) and no collision. These are whole
explorations (about a second of wall time each), so they are marked slow; CI runs them.
"""

from __future__ import annotations

import pytest

from toponav.experiment.episode import EpisodeConfig, run_episode
from toponav.world import arena_names

SEEDS = range(5)


@pytest.mark.slow
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("planner", ["value-iteration", "topological"])
@pytest.mark.parametrize("arena", arena_names())
def test_paper_arena_explored_completely(arena, planner, seed):
    result = run_episode(EpisodeConfig(world=arena, planner=planner, seed=seed))
    assert result.status == "complete", result.reason
    assert result.coverage >= 0.99
    assert result.collisions == 0
    # The explorer cannot beat physics: time is at least the sensing lower bound.
    assert result.sim_time_s >= result.lower_bound_s

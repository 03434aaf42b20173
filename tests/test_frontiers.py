"""Frontier detection, clustering, ranking and path descent on hand-made masks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csgraph, csr_matrix

from toponav.errors import InvalidParameterError
from toponav.explore.frontiers import (
    cluster_frontiers,
    descend_path,
    frontier_mask,
    rank_frontiers,
)


def _grid_distance(passable, source):
    """Exact 8-connected shortest-path distances (1 / sqrt 2 steps) via scipy's Dijkstra."""
    rows, cols = passable.shape
    src, dst, w = [], [], []
    for r in range(rows):
        for c in range(cols):
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols and passable[r, c] and passable[rr, cc]:
                    src.append(r * cols + c)
                    dst.append(rr * cols + cc)
                    w.append(np.hypot(dr, dc))
    graph = csr_matrix((w, (src, dst)), shape=(rows * cols,) * 2)
    dist = csgraph.dijkstra(graph, directed=False, indices=source[0] * cols + source[1])
    return dist.reshape(rows, cols)


def test_frontier_cells_are_free_cells_touching_unknown():
    free = np.zeros((5, 7), bool)
    free[1:4, 1:4] = True
    unknown = np.zeros_like(free)
    unknown[1:4, 4:6] = True
    mask = frontier_mask(free, unknown)
    assert mask[1:4, 3].all()
    assert mask.sum() == 3  # only the column next to the unknown block
    # diagonal contact does not count (4-neighbourhood)
    unknown2 = np.zeros_like(free)
    unknown2[0, 4] = True
    assert not frontier_mask(free, unknown2).any()
    with pytest.raises(InvalidParameterError):
        frontier_mask(free, unknown[:, :3])


def test_clusters_are_eight_connected_and_small_ones_dropped():
    mask = np.zeros((6, 6), bool)
    mask[0, 0] = mask[1, 1] = mask[2, 2] = True  # diagonal chain: one cluster of 3
    mask[5, 5] = True  # a lone cell
    labels, n = cluster_frontiers(mask)
    assert n == 2
    labels, n = cluster_frontiers(mask, min_cells=2)
    assert n == 1
    assert labels[5, 5] == 0
    assert set(np.unique(labels)) == {0, 1}


def test_ranking_uses_path_distance_not_straight_line():
    # A wall between the robot and a frontier that is close in a straight line.
    passable = np.ones((9, 15), bool)
    passable[0:7, 7] = False  # wall open only at the bottom rows
    robot = (1, 5)
    dist = _grid_distance(passable, robot)
    labels = np.zeros((9, 15), np.int32)
    labels[1, 9] = 1   # right behind the wall: 4 cells straight, far by path
    labels[1, 0] = 2   # 5 cells away on the robot's side
    ranked = rank_frontiers(labels, 2, dist, 0.01, reach_cells=0.0, gain_scale=0.0)
    assert [f.label for f in ranked] == [2, 1]
    assert ranked[1].distance_m > 0.1  # around the wall, not 0.04 m
    # The gain term favours the larger frontier when distances are close.
    labels[2:8, 0] = 2
    ranked = rank_frontiers(labels, 2, dist, 0.01, reach_cells=0.0)
    assert ranked[0].label == 2
    assert ranked[0].size_cells == 7


def test_unreachable_and_blacklisted_frontiers_are_skipped():
    passable = np.ones((5, 10), bool)
    passable[:, 5] = False  # the right half is sealed off
    dist = _grid_distance(passable, (2, 1))
    labels = np.zeros((5, 10), np.int32)
    labels[2, 8] = 1
    labels[0, 2] = 2
    ranked = rank_frontiers(labels, 2, dist, 0.01, reach_cells=1.5)
    assert [f.label for f in ranked] == [2]
    goal = ranked[0].goal_rc
    assert np.hypot(goal[0] - 0, goal[1] - 2) <= 1.5
    blacklist = np.zeros((5, 10), bool)
    blacklist[0, 2] = True
    assert rank_frontiers(labels, 2, dist, 0.01, reach_cells=1.5, blacklist=blacklist) == []


def test_descend_path_walks_from_robot_to_goal_through_free_cells():
    passable = np.ones((9, 15), bool)
    passable[0:7, 7] = False
    dist = _grid_distance(passable, (1, 5))
    path = descend_path(dist, (1, 9))
    assert tuple(path[0]) == (1, 5)
    assert tuple(path[-1]) == (1, 9)
    assert passable[path[:, 0], path[:, 1]].all()
    steps = np.abs(np.diff(path, axis=0))
    assert steps.max() <= 1
    length = np.hypot(*np.diff(path, axis=0).T).sum()
    assert length == pytest.approx(dist[1, 9])
    with pytest.raises(InvalidParameterError, match="goal_rc"):
        descend_path(np.where(passable, dist, np.inf), (3, 7))

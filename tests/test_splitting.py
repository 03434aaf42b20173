"""Algorithm 3 (Rosin-West) and Wall-Danielsson splitting, with the free-space rule."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from tests.maps_catalogue import check_topology

from toponav.errors import InvalidParameterError
from toponav.frame import GridFrame
from toponav.raycast import segment_is_clear
from toponav.topology import build_graph
from toponav.topology.splitting import max_deviation_index, split_flags, split_index, split_paths


def line(points):
    """Pixel path through the given corner points (axis-aligned or diagonal runs)."""
    out = [points[0]]
    for (r0, c0), (r1, c1) in itertools.pairwise(points):
        n = max(abs(r1 - r0), abs(c1 - c0))
        for k in range(1, n + 1):
            out.append((r0 + round(k * (r1 - r0) / n), c0 + round(k * (c1 - c0) / n)))
    return np.array(out, np.int64)


OPEN = np.zeros((40, 40), bool)


@pytest.mark.parametrize("method", ["rosin-west", "wall-danielsson"])
def test_straight_chain_is_not_split(method):
    (cuts,) = split_paths([line([(5, 2), (5, 30)])], OPEN, limit_cells=1.0, method=method)
    assert cuts.tolist() == [0, 28]


def test_rosin_west_splits_an_l_at_its_corner():
    path = line([(2, 2), (2, 20), (20, 20)])
    (cuts,) = split_paths([path], OPEN, limit_cells=2.0)
    assert cuts.tolist() == [0, 18, 36]


def test_rosin_west_limit_controls_the_number_of_vertices():
    # A quarter-circle-like staircase: the smaller the LIMIT, the more vertices.
    theta = np.linspace(0, np.pi / 2, 60)
    arc = np.stack([30 - 25 * np.cos(theta), 5 + 25 * np.sin(theta)], 1)
    pts = np.unique(np.round(arc), axis=0)
    order = np.argsort(pts[:, 1])
    path = line([tuple(map(int, p)) for p in pts[order]])
    counts = [len(split_paths([path], OPEN, limit_cells=lim)[0]) for lim in (4.0, 1.0, 0.3)]
    assert counts[0] < counts[1] < counts[2]
    # Each piece deviates at most LIMIT from its segment.
    cuts = split_paths([path], OPEN, limit_cells=1.0)[0]
    for a, b in itertools.pairwise(cuts):
        p0, p1 = path[a].astype(float), path[b].astype(float)
        d = p1 - p0
        for q in path[a : b + 1].astype(float):
            e = q - p0
            assert abs(e[0] * d[1] - e[1] * d[0]) / np.hypot(*d) <= 1.0 + 1e-9


def test_wall_danielsson_splits_an_l_too():
    path = line([(2, 2), (2, 20), (20, 20)])
    (cuts,) = split_paths([path], OPEN, limit_cells=1.0, method="wall-danielsson")
    assert len(cuts) >= 3
    assert any(abs(int(c) - 18) <= 2 for c in cuts[1:-1])


def test_segment_through_an_obstacle_is_split_even_within_the_limit():
    # A shallow arc around a wall corner: deviation below LIMIT, but the chord is blocked.
    blocked = np.zeros((12, 30), bool)
    blocked[5:8, 12:16] = True
    path = line([(6, 2), (8, 12), (8, 16), (6, 27)])
    assert not blocked[path[:, 0], path[:, 1]].any()
    (cuts,) = split_paths([path], blocked, limit_cells=10.0)
    assert len(cuts) > 2
    for a, b in itertools.pairwise(cuts):
        (r0, c0), (r1, c1) = path[a], path[b]
        assert segment_is_clear(blocked, c0 + 0.5, r0 + 0.5, c1 + 0.5, r1 + 0.5)
    # Without the obstacle the same chain is one segment.
    (free_cuts,) = split_paths([path], np.zeros_like(blocked), limit_cells=10.0)
    assert len(free_cuts) == 2


def test_self_loop_is_always_split():
    ring = line([(2, 2), (2, 6), (6, 6), (6, 2), (2, 2)])
    (cuts,) = split_paths([ring], OPEN, limit_cells=100.0)
    assert len(cuts) >= 3


def test_max_deviation_index():
    assert max_deviation_index(line([(0, 0), (0, 1)])) == -1
    assert max_deviation_index(line([(0, 0), (0, 5), (5, 5)])) == 5
    assert max_deviation_index(line([(0, 0), (0, 6)])) == 3  # straight: its middle pixel


def test_split_index_works_on_a_slice_of_a_pool():
    pool = np.concatenate([line([(9, 9), (9, 12)]), line([(0, 0), (0, 5), (5, 5)])])
    assert split_index(pool[:, 0], pool[:, 1], 4, len(pool) - 1) == 4 + 5
    assert split_index(pool[:, 0], pool[:, 1], 0, 1) == -1


@pytest.mark.parametrize("method", ["rosin-west", "wall-danielsson"])
def test_flags_over_concatenated_chains_are_the_per_chain_vertices(method):
    paths = [
        line([(2, 2), (2, 30), (20, 30)]),
        line([(5, 5), (30, 20)]),
        line([(3, 3), (3, 9), (9, 9), (9, 3), (3, 3)]),
    ]
    offsets = np.cumsum([0] + [len(p) for p in paths])
    flags = split_flags(np.concatenate(paths), offsets, OPEN, limit_cells=1.0, method=method)
    cuts = split_paths(paths, OPEN, limit_cells=1.0, method=method)
    for i, c in enumerate(cuts):
        assert np.array_equal(np.flatnonzero(flags[offsets[i] : offsets[i + 1]]), c)
        assert c[0] == 0
        assert c[-1] == len(paths[i]) - 1


def test_bad_parameters():
    with pytest.raises(InvalidParameterError, match="method"):
        split_paths([line([(0, 0), (0, 3)])], OPEN, limit_cells=1.0, method="douglas")
    with pytest.raises(InvalidParameterError, match="limit_cells"):
        split_paths([line([(0, 0), (0, 3)])], OPEN, limit_cells=0.0)
    assert split_paths([], OPEN, limit_cells=1.0) == []


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(3, 30), st.integers(3, 30)), elements=st.booleans()),
    st.sampled_from(["rosin-west", "wall-danielsson"]),
    st.floats(0.5, 8.0),
)
def test_random_maps_every_edge_segment_in_free_space(free, method, limit_cells):
    frame = GridFrame(free.shape, 0.1)
    topo = build_graph(
        free,
        frame,
        method=method,
        split_limit_m=limit_cells * 0.1,
        prune_length_m=0.0,
        min_component_m2=0.0,
    )
    check_topology(topo, free)

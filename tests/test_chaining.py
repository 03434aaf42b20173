"""Algorithm 2 (chaining) with the paper's two fixes and the skeleton-graph pitfalls."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from tests.maps_catalogue import parse

from toponav.errors import InvalidParameterError
from toponav.topology.chaining import KIND_END, KIND_JUNCTION, KIND_RING, chain_skeleton
from toponav.topology.thinning import thin


def sk(text: str) -> np.ndarray:
    return parse(text.replace("#", "x").replace(".", "#").replace("x", "."))


def ownership(chains, skeleton):
    count = np.zeros(skeleton.shape, int)
    count[chains.node_label >= 0] += 1
    for p in chains.paths:
        np.add.at(count, (p[1:-1, 0], p[1:-1, 1]), 1)
    return count


def assert_partition(chains, skeleton):
    count = ownership(chains, skeleton)
    assert (count[skeleton] == 1).all()
    assert (count[~skeleton] == 0).all()
    for p in chains.paths:  # every chain is an 8-connected pixel walk
        assert len(p) >= 2
        assert (np.abs(np.diff(p, axis=0)).max(axis=1) == 1).all()


def test_line_is_two_ends_and_one_chain():
    c = chain_skeleton(
        sk("""
        .......
        .#####.
        .......""")
    )
    assert c.n_nodes == 2
    assert c.n_chains == 1
    assert list(c.node_kind) == [KIND_END, KIND_END]
    assert len(c.paths[0]) == 5


def test_closed_ring_without_junction_is_a_cycle():
    skel = sk("""
        ........
        ..####..
        .#....#.
        .#....#.
        ..####..
        ........""")
    c = chain_skeleton(skel)
    assert c.n_nodes == 1
    assert c.node_kind[0] == KIND_RING
    assert c.n_chains == 1
    assert c.src[0] == c.dst[0] == 0
    p = c.paths[0]
    assert np.array_equal(p[0], p[-1])  # closed
    assert len(p) == skel.sum() + 1
    assert_partition(c, skel)


def test_junction_of_several_touching_pixels_is_one_node():
    # A 2 x 2 core with four diagonal arms: all four core pixels are needed (junction pixels).
    skel = sk("""
        ........
        .#....#.
        ..#..#..
        ...##...
        ...##...
        ..#..#..
        .#....#.
        ........""")
    c = chain_skeleton(skel)
    junctions = np.flatnonzero(c.node_kind == KIND_JUNCTION)
    assert len(junctions) == 1
    assert (c.node_label == junctions[0]).sum() == 4
    assert c.n_chains == 4
    assert_partition(c, skel)


def test_one_pixel_tip_edge_is_kept():
    skel = sk("""
        .........
        ....#....
        .#######.
        .........""")
    c = chain_skeleton(skel)
    lengths = sorted(len(p) for p in c.paths)
    assert c.n_chains == 3
    assert lengths[0] == 2  # the tip: a chain with no interior pixel
    assert_partition(c, skel)


def test_two_chains_between_the_same_nodes_are_both_kept():
    skel = sk("""
        ...........
        ...#####...
        ..#.....#..
        ##.......##
        ..#.....#..
        ...#####...
        ...........""")
    c = chain_skeleton(skel)
    pairs = [tuple(sorted((a, b))) for a, b in zip(c.src, c.dst, strict=True)]
    junction_ids = set(np.flatnonzero(c.node_kind == KIND_JUNCTION).tolist())
    between = [p for p in pairs if set(p) <= junction_ids and p[0] != p[1]]
    assert len(between) == 2
    assert between[0] == between[1]
    assert_partition(c, skel)


def test_fig6_chain_never_starts_from_an_already_consumed_pixel():
    # Fig. 6: two neighbours of a node (x-1, x-2) touch each other; the chain from x-2 consumes
    # x-1. Started again from x-1 it would duplicate the chain.
    skel = sk("""
        ........
        .#......
        ..#.....
        ..##....
        ....###.
        ........""")
    c = chain_skeleton(skel)
    seen = [tuple(map(tuple, p[1:-1])) for p in c.paths]
    interiors = [px for s in seen for px in s]
    assert len(interiors) == len(set(interiors))
    assert_partition(c, skel)


def test_fig7_chain_stops_at_the_node_and_does_not_run_past_it():
    # Fig. 7: a branch leaves a node next to another branch; continuing past the node would
    # swallow the second branch and leave it unconnected to the node.
    skel = sk("""
        ..........
        .#.....#..
        ..#...#...
        ...#.#....
        ....#.....
        ....#.....
        ....#.....
        ..........""")
    c = chain_skeleton(skel)
    assert c.n_chains == 3
    junction = int(np.flatnonzero(c.node_kind == KIND_JUNCTION)[0])
    for a, b in zip(c.src, c.dst, strict=True):
        assert junction in (a, b)  # every branch is linked to the node
        assert a != b
    assert_partition(c, skel)


def test_isolated_pixel_is_one_end_node_without_chains():
    c = chain_skeleton(np.ones((1, 1), bool))
    assert c.n_nodes == 1
    assert c.n_chains == 0
    empty = chain_skeleton(np.zeros((3, 3), bool))
    assert (empty.n_nodes, empty.n_chains) == (0, 0)


def test_route_to_node_reaches_the_representative():
    skel = sk("""
        ........
        .#....#.
        ..#..#..
        ...##...
        ...##...
        ..#..#..
        .#....#.
        ........""")
    c = chain_skeleton(skel)
    j = int(np.flatnonzero(c.node_kind == KIND_JUNCTION)[0])
    for r, col in np.argwhere(c.node_label == j):
        route = c.route_to_node(int(r), int(col))
        assert tuple(route[-1]) == tuple(c.node_rc[j])
        assert (np.abs(np.diff(route, axis=0)).max(axis=1, initial=1) == 1).all()


def test_rejects_non_boolean():
    with pytest.raises(InvalidParameterError, match="skeleton"):
        chain_skeleton(np.ones((3, 3), int))


@settings(max_examples=120, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 25), st.integers(1, 25)), elements=st.booleans()))
def test_random_skeletons_every_pixel_in_exactly_one_chain_or_node(free):
    skel = thin(free)
    c = chain_skeleton(skel)
    assert_partition(c, skel)
    # Chain ends are pixels of the chain's own nodes.
    for a, b, p in zip(c.src, c.dst, c.paths, strict=True):
        assert c.node_label[tuple(p[0])] == a
        assert c.node_label[tuple(p[-1])] == b


@settings(max_examples=60, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 20), st.integers(1, 20)), elements=st.booleans()))
def test_raw_thick_input_is_also_partitioned(mask):
    c = chain_skeleton(mask)
    assert_partition(c, mask)


def test_anchored_paths_are_the_chains_routed_to_their_node_pixels():
    rng = np.random.default_rng(4)
    for _ in range(200):
        skeleton = rng.random(tuple(int(n) for n in rng.integers(3, 30, 2))) < 0.6
        chains = chain_skeleton(skeleton)  # thick input: large junction clusters
        assert len(chains.anchored_paths) == chains.n_chains
        for a, b, raw, path in zip(
            chains.src, chains.dst, chains.paths, chains.anchored_paths, strict=True
        ):
            head = chains.route_to_node(*raw[0].tolist())
            tail = chains.route_to_node(*raw[-1].tolist())
            assert np.array_equal(path, np.concatenate([head[::-1], raw[1:-1], tail]))
            assert path[0].tolist() == chains.node_rc[a].tolist()
            assert path[-1].tolist() == chains.node_rc[b].tolist()
        # The flat pool the pruning reads holds the same pixels, chain after chain.
        pool, offsets = chains.anchored_pixels, chains.anchored_offsets
        assert pool.dtype == offsets.dtype == np.int64
        assert pool.shape == (offsets[-1], 2)
        assert offsets[0] == 0
        assert len(offsets) == chains.n_chains + 1
        for i, path in enumerate(chains.anchored_paths):
            assert np.array_equal(pool[offsets[i] : offsets[i + 1]], path)


def test_anchored_pool_of_a_skeleton_without_chains_is_empty():
    chains = chain_skeleton(np.zeros((4, 4), bool))
    assert chains.anchored_pixels.shape == (0, 2)
    assert chains.anchored_offsets.tolist() == [0]

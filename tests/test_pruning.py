"""Pruning: spurs (length, corridor half-width, repeated until stable) and unknown space."""

from __future__ import annotations

import dataclasses

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage
from tests.maps_catalogue import CATALOGUE, EIGHT, check_topology, parse

from toponav.frame import GridFrame
from toponav.topology import build_graph
from toponav.topology.chaining import chain_skeleton
from toponav.topology.pruning import (
    PrunedChains,
    clearance_cells,
    path_length_cells,
    path_lengths_cells,
    prune_chains,
)
from toponav.topology.thinning import thin

FRAME_RES = 0.1


def test_path_length_counts_diagonals_as_sqrt2():
    assert path_length_cells(np.array([[0, 0]])) == 0.0
    assert np.isclose(path_length_cells(np.array([[0, 0], [0, 1], [1, 2], [2, 3]])), 1 + 2 * 2**0.5)


def test_path_lengths_are_the_single_path_floats():
    rng = np.random.default_rng(3)
    paths = [np.cumsum(rng.integers(-1, 2, (int(k), 2)), axis=0) for k in rng.integers(1, 80, 50)]
    assert path_lengths_cells(paths) == [path_length_cells(p) for p in paths]
    assert path_lengths_cells([]) == []


def test_clearance_is_exact_euclidean():
    mask = np.zeros((20, 20), bool)
    mask[10, 10] = True
    d = clearance_cells(mask, np.array([[10, 13], [14, 13], [10, 10]]), border=False)
    assert np.allclose(d, [3.0, 5.0, 0.0])
    edge = clearance_cells(np.zeros((5, 5), bool), np.array([[2, 2]]), border=True)
    assert np.allclose(edge, [3.0])  # the raster's border counts as blocked
    assert np.isinf(clearance_cells(mask, np.array([[0, 0]]), border=False, cap_cells=5.0)[0])
    assert np.isinf(clearance_cells(np.zeros((3, 3), bool), np.array([[1, 1]]), border=False)[0])


def test_clearance_matches_the_distance_transform():
    rng = np.random.default_rng(1)
    mask = rng.random((30, 40)) < 0.05
    q = np.argwhere(rng.random((30, 40)) < 0.2)
    exact = ndimage.distance_transform_edt(~mask)[q[:, 0], q[:, 1]]
    assert np.allclose(clearance_cells(mask, q, border=False), exact)


def _spur_tree() -> np.ndarray:
    skel = np.zeros((8, 32), bool)
    skel[5, 1:31] = True  # main line
    skel[2:5, 15] = True  # a branch up to a fork
    skel[1, 14] = skel[1, 16] = True  # the fork's two one-pixel spurs
    return skel


def _spurs_only(skel: np.ndarray, length_cells: float, **kwargs) -> PrunedChains:
    return prune_chains(
        chain_skeleton(skel),
        np.zeros_like(skel),
        min_hole_cells=0.0,
        prune_length_cells=length_cells,
        spur_clearance_ratio=0.0,
        **kwargs,
    )


def _check_anchored(p: PrunedChains) -> None:
    """Every chain runs from its src node's pixel to its dst's; degrees count chain ends."""
    for i in range(p.n_chains):
        path = p.path(i)
        assert tuple(path[0]) == tuple(p.node_rc[p.src[i]])
        assert tuple(path[-1]) == tuple(p.node_rc[p.dst[i]])
        assert np.abs(np.diff(path, axis=0)).max(initial=1) == 1  # 8-connected pixels
    ends = np.bincount(np.concatenate([p.src, p.dst]), minlength=len(p.node_rc))
    assert np.array_equal(ends, p.degree)


def test_spurs_are_pruned_repeatedly_until_stable():
    skel = _spur_tree()
    assert chain_skeleton(skel).n_chains == 5
    p = _spurs_only(skel, 4.0)
    # Round 1 removes the fork's spurs, round 2 the branch that became a spur.
    assert p.n_spurs_removed == 3
    assert p.n_chains == 1
    assert {tuple(p.node_rc[p.src[0]]), tuple(p.node_rc[p.dst[0]])} == {(5, 1), (5, 30)}
    assert len(p.path(0)) == 30  # the two halves of the main line were merged into one chain
    assert len(p.node_rc) == 2  # the spurs' tips and the merged junctions are gone
    _check_anchored(p)


def test_long_branch_is_kept():
    p = _spurs_only(_spur_tree(), 0.5)
    assert p.n_chains == 5
    assert p.n_spurs_removed == 0
    _check_anchored(p)


def test_tip_is_cut_back_to_the_first_pixel_beyond_the_margin():
    skel = np.zeros((5, 40), bool)
    skel[2, 1:39] = True
    unknown = np.zeros_like(skel)
    unknown[:, 35:] = True
    p = _spurs_only(skel, 0.0, unknown=unknown, margin_cells=4.0)
    assert p.n_unknown_cuts == 1
    assert p.n_chains == 1
    # Column 31 is the first pixel from the old tip (2, 38) at least 4 cells from column 35.
    assert {tuple(rc) for rc in p.node_rc} == {(2, 1), (2, 31)}
    assert len(p.path(0)) == 31
    _check_anchored(p)


def test_chains_of_every_catalogue_map_stay_anchored():
    for case in CATALOGUE:
        blocked = ~case.free
        chains = chain_skeleton(thin(case.free))
        p = prune_chains(
            chains, blocked, min_hole_cells=4.0, prune_length_cells=3.0, spur_clearance_ratio=2.0
        )
        _check_anchored(p)
        assert np.all(np.diff(p.node_ids) > 0)
        assert p.n_chains <= chains.n_chains
        # Chains without the chaining kernel's flat pool: the same pruning from their paths.
        bare = dataclasses.replace(chains, anchored_pixels=None, anchored_offsets=None)
        q = prune_chains(
            bare, blocked, min_hole_cells=4.0, prune_length_cells=3.0, spur_clearance_ratio=2.0
        )
        for name in ("node_ids", "node_rc", "degree", "src", "dst", "pixels", "offsets"):
            assert np.array_equal(getattr(p, name), getattr(q, name))


def test_spur_shorter_than_the_corridor_half_width_is_pruned():
    free = parse("""
        ##############################
        #............................#
        #............................#
        #............................#
        #............................#
        #............................#
        #............................#
        #............................#
        ##############.###############
        ##############################""")
    raw = build_graph(
        free, GridFrame(free.shape, FRAME_RES), prune_length_m=0.0, spur_clearance_ratio=0.0
    )
    pruned = build_graph(free, GridFrame(free.shape, FRAME_RES), prune_length_m=0.0)
    assert pruned.n_nodes < raw.n_nodes
    assert sum(1 for _, k in pruned.graph.nodes(data="kind") if k == "junction") == 0


def test_tips_are_cut_back_from_unknown_space():
    free = np.zeros((9, 60), bool)
    free[2:7, 1:59] = True
    unknown = np.zeros_like(free)
    unknown[:, 45:] = True
    frame = GridFrame(free.shape, FRAME_RES)
    topo = build_graph(free & ~unknown, frame, unknown=unknown, unknown_margin_m=0.5)

    def d(rc):
        return clearance_cells(unknown, np.array([rc]), border=False)[0]

    for _, a in topo.graph.nodes(data=True):
        assert d((a["row"], a["col"])) >= 5.0 - 1e-9
    plain = build_graph(free & ~unknown, frame)
    nearest = min(d((a["row"], a["col"])) for _, a in plain.graph.nodes(data=True))
    assert nearest < 5.0  # without the unknown mask the tip runs up to the unexplored edge


def test_unknown_pruning_keeps_a_component_alive():
    free = np.zeros((7, 12), bool)
    free[2:5, 2:10] = True
    unknown = ~free
    frame = GridFrame(free.shape, FRAME_RES)
    topo = build_graph(free, frame, unknown=unknown, unknown_margin_m=5.0)
    assert topo.n_nodes == 1  # the whole chain is near unknown: its farthest pixel stays
    assert nx.number_connected_components(topo.graph) == 1


def test_prune_unknown_without_unknown_cells_changes_nothing():
    skel = _spur_tree()
    p = _spurs_only(skel, 0.0, unknown=np.zeros_like(skel), margin_cells=3.0)
    assert p.n_unknown_cuts == 0
    assert p.n_chains == 5


@settings(max_examples=80, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(4, 30), st.integers(4, 30)), elements=st.booleans()),
    st.integers(0, 2),
)
def test_each_large_enough_component_is_exactly_one_graph_component(free, smooth):
    if smooth:
        free = ndimage.binary_opening(free, iterations=1) | (free & (smooth == 2))
    frame = GridFrame(free.shape, FRAME_RES)
    topo = build_graph(free, frame, prune_length_m=0.5, min_component_m2=0.05)
    check_topology(topo, free)
    labels, _ = ndimage.label(free, structure=EIGHT)
    sizes = np.bincount(labels.ravel())[1:]
    assert nx.number_connected_components(topo.graph) == int((sizes >= 5).sum())


@settings(max_examples=40, deadline=None)
@given(
    arrays(np.bool_, st.tuples(st.integers(4, 24), st.integers(4, 24)), elements=st.booleans()),
    arrays(np.bool_, st.tuples(st.just(24), st.just(24)), elements=st.booleans()),
)
def test_random_unknown_masks_keep_components_and_free_segments(free, unknown_big):
    unknown = unknown_big[: free.shape[0], : free.shape[1]] & ~free
    topo = build_graph(free, GridFrame(free.shape, FRAME_RES), unknown=unknown)
    check_topology(topo, free)


def _corridor_with_speck() -> np.ndarray:
    free = np.zeros((11, 40), bool)
    free[1:10, 1:39] = True
    free[5, 20] = False  # a one-cell noise speck in the middle of the corridor
    return free


def test_loop_around_a_noise_speck_collapses_to_one_chain():
    free = _corridor_with_speck()
    frame = GridFrame(free.shape, FRAME_RES)
    kept = build_graph(free, frame, min_hole_m2=0.0)
    assert nx.cycle_basis(kept.graph)  # the loop around the speck is there
    pruned = build_graph(free, frame)
    assert not nx.cycle_basis(pruned.graph)
    assert pruned.n_nodes < kept.n_nodes
    check_topology(pruned, free)  # every segment still avoids the speck
    assert not pruned.free[5, 20]


def test_loop_rule_keeps_the_shorter_chain_around_a_speck():
    free = _corridor_with_speck()
    chains = chain_skeleton(thin(free))
    kept = prune_chains(
        chains, ~free, min_hole_cells=0.0, prune_length_cells=0.0, spur_clearance_ratio=0.0
    )
    pruned = prune_chains(
        chains, ~free, min_hole_cells=4.0, prune_length_cells=0.0, spur_clearance_ratio=0.0
    )
    assert kept.n_loop_chains_removed == 0
    assert pruned.n_loop_chains_removed >= 1
    assert pruned.n_chains < kept.n_chains
    _check_anchored(pruned)

    # The same nodes stay connected.
    def components(p):
        g = nx.MultiGraph(zip(p.src.tolist(), p.dst.tolist(), strict=True))
        g.add_nodes_from(range(len(p.node_rc)))
        return nx.number_connected_components(g)

    assert components(pruned) == components(kept)


def test_loop_around_a_real_obstacle_is_kept():
    free = _corridor_with_speck()
    free[4:7, 19:22] = False  # 9 cells: above the default 4-cell limit
    topo = build_graph(free, GridFrame(free.shape, FRAME_RES))
    assert nx.cycle_basis(topo.graph)

"""Algorithm 1 (thinning): the published rule's defects and the fixed rule's invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import ndimage
from tests.maps_catalogue import components_and_holes, removable_pixels

from toponav.errors import InvalidParameterError
from toponav.topology.thinning import NEIGHBOUR_OFFSETS, thin, thin_passes, thin_published


def test_neighbours_are_labelled_counter_clockwise_from_north():
    # Image rows grow downwards: angle of (drow, dcol) as displayed is atan2(-drow, dcol).
    angles = [math.atan2(-dr, dc) for dr, dc in NEIGHBOUR_OFFSETS]
    assert tuple(NEIGHBOUR_OFFSETS[0]) == (-1, 0)
    steps = [(angles[(k + 1) % 8] - angles[k]) % (2 * math.pi) for k in range(8)]
    assert np.allclose(steps, math.pi / 4)


@pytest.mark.parametrize("side", [2, 4, 6, 8])
def test_vanishing_room_published_rule_erases_even_square_rooms(side):
    room = np.ones((side, side), bool)
    assert not thin_published(room).any()
    kept = thin(room)
    assert kept.any()
    assert components_and_holes(kept) == (1, 0)


def test_vanishing_room_keeps_a_medial_remnant():
    room = np.zeros((9, 9), bool)
    room[2:7, 2:7] = True
    sk = thin(room)
    assert 1 <= sk.sum() <= 9
    assert components_and_holes(sk) == (1, 0)
    # Its medial remnant reaches the centre (4, 4) of the square.
    assert sk[3:6, 3:6].any()


def _staircase_between_rooms(n: int) -> np.ndarray:
    free = np.zeros((n + 12, n + 14), bool)
    free[1:6, 1:6] = True  # room at the top left
    free[n + 4 : n + 9, n + 5 : n + 10] = True  # room at the bottom right
    for i in range(n):  # a 4-connected staircase two pixels a row joins them
        free[i + 5, i + 5] = free[i + 5, i + 6] = True
    assert components_and_holes(free) == (1, 0)
    return free


def test_staircase_published_rule_leaves_corner_pixels_fixed_rule_removes_them():
    n = 14
    free = _staircase_between_rooms(n)
    sk = thin(free)
    assert not removable_pixels(sk).any()
    assert components_and_holes(sk) == (1, 0)
    # The diagonal corridor survives as a one-pixel diagonal line: one pixel per row.
    band = sk[8 : n + 2]
    assert band.sum(axis=1).tolist() == [1] * (n - 6)
    # The published rule leaves two-pixel staircases behind.
    assert removable_pixels(thin_published(free)).any()


def test_no_2x2_block_left_in_a_thick_blob():
    blob = ndimage.binary_dilation(np.pad(np.eye(20, dtype=bool), 3), iterations=3)
    sk = thin(blob)
    blocks = sk[:-1, :-1] & sk[1:, :-1] & sk[:-1, 1:] & sk[1:, 1:]
    assert not blocks.any()


def test_input_not_modified_and_dtype_checked():
    free = np.ones((6, 6), bool)
    before = free.copy()
    thin(free)
    assert np.array_equal(free, before)
    with pytest.raises(InvalidParameterError, match="boolean"):
        thin(np.ones((3, 3), np.uint8))
    with pytest.raises(InvalidParameterError, match="2-D"):
        thin(np.ones(3, bool))


def test_passes_grow_with_half_width_not_image_size():
    _, narrow = thin_passes(np.pad(np.ones((6, 200), bool), 1))
    _, wide = thin_passes(np.pad(np.ones((30, 200), bool), 1))
    assert narrow <= 5 < wide <= 30


def test_edge_cases():
    assert not thin(np.zeros((1, 1), bool)).any()
    assert thin(np.ones((1, 1), bool)).all()
    assert thin(np.ones((1, 7), bool)).sum() == 7  # a line is its own skeleton


random_maps = arrays(
    np.bool_, st.tuples(st.integers(1, 24), st.integers(1, 24)), elements=st.booleans()
)


def _independently_simple(sk: np.ndarray, r: int, c: int) -> bool:
    """Whether deleting (r, c) keeps its 3 x 3 window's topology (8/4), checked by labelling."""
    win = np.pad(sk, 1)[r : r + 3, c : c + 3].copy()
    win[1, 1] = False
    n_fg = ndimage.label(win, structure=np.ones((3, 3)))[1]
    four_bg = not (win[0, 1] and win[1, 0] and win[1, 2] and win[2, 1])
    return n_fg == 1 and four_bg


def test_checks_agree_with_an_independent_simple_point_test():
    rng = np.random.default_rng(5)
    for _ in range(30):
        sk = thin(ndimage.binary_opening(rng.random((30, 30)) < 0.7))
        for r, c in np.argwhere(sk):
            n4 = sum(
                np.pad(sk, 1)[r + 1 + dr, c + 1 + dc]
                for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))
            )
            # A staircase corner: exactly two 4-neighbours, the pixel itself not needed.
            if n4 == 2 and np.pad(sk, 1)[r : r + 3, c : c + 3].sum() == 3:
                assert not _independently_simple(sk, r, c), (r, c)
        blocks = np.argwhere(sk[:-1, :-1] & sk[1:, :-1] & sk[:-1, 1:] & sk[1:, 1:])
        for r, c in blocks:
            for dr in (0, 1):
                for dc in (0, 1):
                    assert not _independently_simple(sk, r + dr, c + dc)


@settings(max_examples=150, deadline=None)
@given(random_maps, st.integers(0, 2))
def test_random_maps_thin_preserves_topology_and_is_one_pixel_wide(free, smooth):
    if smooth:
        free = ndimage.binary_closing(free, iterations=smooth) & free | free
    sk = thin(free)
    assert not (sk & ~free).any()
    assert components_and_holes(sk) == components_and_holes(free)
    assert not removable_pixels(sk).any()
    assert np.array_equal(thin(sk), sk)  # idempotent

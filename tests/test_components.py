"""Connected-component labelling (toponav.topology.components) against scipy.ndimage.label."""

import numpy as np
import pytest
from scipy import ndimage

from toponav.topology.components import drop_small, label


@pytest.mark.parametrize("eight", [True, False])
def test_labels_equal_scipy_on_random_masks(eight):
    rng = np.random.default_rng(7)
    structure = np.ones((3, 3), bool) if eight else None
    for _ in range(300):
        shape = tuple(int(n) for n in rng.integers(1, 30, 2))
        mask = rng.random(shape) < rng.uniform(0.05, 0.95)
        ref, n = ndimage.label(mask, structure=structure)
        labels, sizes, first = label(mask, eight=eight)
        assert np.array_equal(labels, ref)
        assert labels.dtype == np.int32
        assert len(sizes) == n + 1
        assert sizes[0] == 0
        assert np.array_equal(sizes[1:], np.bincount(ref.ravel(), minlength=n + 1)[1:])
        flat = ref.ravel()
        assert first[0] == -1
        for k in range(1, n + 1):
            assert first[k] == np.flatnonzero(flat == k)[0]


def test_empty_and_full_masks():
    labels, sizes, first = label(np.zeros((3, 4), bool))
    assert not labels.any()
    assert sizes.tolist() == [0]
    assert first.tolist() == [-1]
    labels, sizes, first = label(np.ones((3, 4), bool), eight=False)
    assert (labels == 1).all()
    assert sizes.tolist() == [0, 12]
    assert first.tolist() == [-1, 0]


def test_diagonal_touch_joins_only_with_eight():
    mask = np.eye(4, dtype=bool)
    assert len(label(mask, eight=True)[1]) == 2
    assert len(label(mask, eight=False)[1]) == 5


@pytest.mark.parametrize("shape", [(0, 5), (5, 0), (0, 0)])
def test_shapes_without_cells(shape):
    labels, sizes, first = label(np.ones(shape, bool))
    assert labels.shape == shape
    assert sizes.tolist() == [0]
    assert first.tolist() == [-1]


def test_runs_across_many_words_equal_scipy():
    # Rows of many 8-cell words, runs starting and ending at every offset of a word.
    rng = np.random.default_rng(11)
    for cols in (7, 8, 9, 15, 16, 17, 63, 64, 65, 200):
        mask = rng.random((12, cols)) < 0.6
        mask[:, -1] = True  # a run ending at the last column
        ref, n = ndimage.label(mask, structure=np.ones((3, 3), bool))
        labels, sizes, _ = label(mask, eight=True)
        assert np.array_equal(labels, ref)
        assert len(sizes) == n + 1


def test_drop_small_keeps_the_large_components_like_scipy():
    rng = np.random.default_rng(5)
    structure = np.ones((3, 3), bool)
    n_dropped = 0
    for _ in range(300):
        shape = tuple(int(n) for n in rng.integers(1, 30, 2))
        mask = rng.random(shape) < rng.uniform(0.05, 0.95)
        min_cells = int(rng.integers(2, 20))
        ref, n = ndimage.label(mask, structure=structure)
        sizes = np.bincount(ref.ravel(), minlength=n + 1)
        keep = sizes >= min_cells
        keep[0] = False
        out = drop_small(mask, min_cells)
        assert out.dtype == np.bool_
        assert np.array_equal(out, keep[ref])
        if keep[1:].all():
            assert out is mask  # nothing dropped: the input itself
        else:
            assert out is not mask
            n_dropped += 1
    assert n_dropped > 50


def test_drop_small_without_threshold_or_cells_returns_the_input():
    mask = np.eye(3, dtype=bool)
    assert drop_small(mask, 1) is mask
    empty = np.zeros((4, 5), bool)
    assert drop_small(empty, 9) is empty
    assert not drop_small(mask, 4).any()

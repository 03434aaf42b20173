"""Connected components of a boolean raster (numba), labelled like ``scipy.ndimage.label``.

The pipeline and the explorer label small grids several times per planning decision, and
scipy's generic labelling (any rank, any structure) and the ``bincount`` / ``find_objects``
calls around it cost more than the work there. Runs of cells joined by union-find give the
labels ``scipy.ndimage.label`` gives (components numbered in the raster order of their first
cell, checked on random masks in the tests), with each component's size and first cell.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["label", "label_kernel", "select_kernel"]


@njit(cache=True)
def _root(parent, i):  # pragma: no cover
    while parent[i] != i:
        parent[i] = parent[parent[i]]  # path halving
        i = parent[i]
    return i


@njit(cache=True)
def label_kernel(mask, eight):  # pragma: no cover
    """Labels (int32, 0 off ``mask``), sizes and first cells of the components of ``mask``.

    ``eight``: 8-connected components, else 4-connected. Returns ``(labels, sizes, first)``
    with ``sizes[0] = 0`` and ``sizes[k]`` the cell count of label ``k``, ``first[k]`` the
    flat index (``row * cols + col``) of its first cell in raster order (``first[0] = -1``).

    Runs of cells along the rows are joined with the overlapping runs of the row above
    (union-find, the root of a set is its first run in raster order), so the cost is one
    read per cell plus one union per touching pair of runs.
    """
    rows, cols = mask.shape
    max_runs = rows * (cols // 2 + 1)
    run_r = np.empty(max_runs, np.int64)
    run_c0 = np.empty(max_runs, np.int64)
    run_c1 = np.empty(max_runs, np.int64)  # one past the run's last column
    parent = np.empty(max_runs, np.int64)
    reach = 1 if eight else 0  # a diagonal touch joins two runs only with 8-connectivity
    n_runs = 0
    prev_start = 0
    prev_end = 0
    for r in range(rows):
        cur_start = n_runs
        p = prev_start
        c = 0
        while c < cols:
            if not mask[r, c]:
                c += 1
                continue
            c0 = c
            while c < cols and mask[r, c]:
                c += 1
            run_r[n_runs] = r
            run_c0[n_runs] = c0
            run_c1[n_runs] = c
            parent[n_runs] = n_runs
            # Runs of the row above touching columns [c0 - reach, c - 1 + reach].
            while p < prev_end and run_c1[p] - 1 < c0 - reach:
                p += 1
            j = p
            while j < prev_end and run_c0[j] <= c - 1 + reach:
                a = _root(parent, j)
                b = _root(parent, n_runs)
                if a < b:
                    parent[b] = a
                elif b < a:
                    parent[a] = b
                j += 1
            n_runs += 1
        prev_start = cur_start
        prev_end = n_runs
    labels = np.zeros((rows, cols), np.int32)
    run_label = np.empty(max(n_runs, 1), np.int32)
    sizes = np.zeros(n_runs + 1, np.int64)
    first = np.full(n_runs + 1, -1, np.int64)
    n = 0
    for i in range(n_runs):
        root = _root(parent, i)
        if root == i:
            n += 1
            run_label[i] = n
            first[n] = run_r[i] * cols + run_c0[i]
        else:
            run_label[i] = run_label[root]  # the root is an earlier run
        k = run_label[i]
        sizes[k] += run_c1[i] - run_c0[i]
        r = run_r[i]
        for c in range(run_c0[i], run_c1[i]):
            labels[r, c] = k
    return labels, sizes[: n + 1].copy(), first[: n + 1].copy()


@njit(cache=True)
def select_kernel(labels, keep):  # pragma: no cover
    """``keep[labels]`` (a boolean raster of the cells whose label is kept), in one pass."""
    rows, cols = labels.shape
    out = np.empty((rows, cols), np.bool_)
    for r in range(rows):
        for c in range(cols):
            out[r, c] = keep[labels[r, c]]
    return out


def label(
    mask: NDArray[np.bool_], *, eight: bool = True
) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.int64]]:
    """Components of ``mask``: ``(labels, sizes, first)`` of :func:`label_kernel`.

    ``labels`` equals ``scipy.ndimage.label(mask, structure)[0]`` with the 8- (``eight``) or
    4-connected structure; the number of components is ``len(sizes) - 1``.
    """
    return label_kernel(np.ascontiguousarray(mask, dtype=np.bool_), bool(eight))

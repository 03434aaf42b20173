"""Connected components of a boolean raster (numba), labelled like ``scipy.ndimage.label``.

The pipeline and the explorer label small grids several times per planning decision, and
scipy's generic labelling (any rank, any structure) and the ``bincount`` / ``find_objects``
calls around it cost more than the work there. Runs of cells joined by union-find give the
labels ``scipy.ndimage.label`` gives (components numbered in the raster order of their first
cell, checked on random masks in the tests), with each component's size and first cell.
:func:`drop_small` (the pipeline's removal of components too small for the robot) reads the
sizes off the same runs and writes the kept runs, without a label raster.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros
from numpy.typing import NDArray

__all__ = ["drop_small", "label", "label_kernel", "neighbour_code", "padded_box_kernel"]


@njit(cache=True, inline="always")
def neighbour_code(img, f, step):  # pragma: no cover
    """8-bit neighbour code of flat pixel ``f`` (row stride ``step``, unsigned), branch-free.

    Bit ``i`` is neighbour ``i`` counter-clockwise from north (N, NW, W, SW, S, SE, E, NE:
    the paper's P2..P9), the order of thinning's rules and of chaining's ``_around``.
    """
    one = np.uint64(1)
    return (
        img[f - step]
        | (img[f - step - one] << 1)
        | (img[f - one] << 2)
        | (img[f + step - one] << 3)
        | (img[f + step] << 4)
        | (img[f + step + one] << 5)
        | (img[f + one] << 6)
        | (img[f - step + one] << 7)
    )


@njit(cache=True)
def padded_box_kernel(mask, pad):  # pragma: no cover
    """The bounding box of ``mask``'s cells, copied into a zeroed, ``pad``-wide frame.

    Returns ``(img, r0, c0, height, width, count)``: ``img`` is the flat uint8 box of
    ``(height + 2 pad) x (width + 2 pad)`` pixels (rounded up to whole 8-byte words, which
    the kernels' word scans read), ``(r0, c0)`` the box's first cell in the raster and
    ``count`` the number of cells. An empty mask gives ``height = width = 0`` at ``(0, 0)``.
    Thinning and chaining work on this box, where raster order is the raster's.
    """
    rows, cols = mask.shape
    # Loops without early exit, which vectorise.
    col_any = np.zeros(cols, np.uint8)
    r0 = rows
    r1 = -1
    for r in range(rows):
        row = mask[r]
        any_in_row = np.uint8(0)
        for c in range(cols):
            col_any[c] |= row[c]
        for c in range(cols):
            any_in_row |= row[c]
        if any_in_row:
            r0 = min(r0, r)
            r1 = r
    if r1 < 0:
        r0 = 0
        c0 = 0
        height = 0
        width = 0
    else:
        c0 = 0
        while not col_any[c0]:
            c0 += 1
        c1 = cols - 1
        while not col_any[c1]:
            c1 -= 1
        height = r1 - r0 + 1
        width = c1 - c0 + 1
    stride = width + 2 * pad
    n = (height + 2 * pad) * stride
    img = np.zeros((n + 7) // 8 * 8, np.uint8)
    count = 0
    for r in range(height):
        src = mask[r0 + r, c0 : c0 + width]
        start = (r + pad) * stride + pad
        dst = img[start : start + width]
        for c in range(width):
            dst[c] = src[c]
            count += src[c]
    return img, r0, c0, height, width, count


@njit(cache=True)
def _runs_kernel(mask, eight):  # pragma: no cover
    """Runs of ``mask`` along its rows and their union-find forest (roots final).

    Returns ``(run_start, run_end, root, n_runs)``: flat index of each run's first cell and
    one past its last, in raster order, and the root of each run's component (its first run
    in raster order). ``eight``: 8-connected, else 4-connected.

    Runs of cells along the rows are joined with the overlapping runs of the row above
    (union-find with path halving, the root of a set is its first run in raster order), so
    the cost is one union per touching pair of runs. The runs of a row are read off its
    transitions (``row[c] != row[c - 1]``), found 8 cells at a time.
    """
    rows, cols = mask.shape
    max_runs = rows * (cols // 2 + 1)
    run_start = np.empty(max_runs, np.int64)  # flat index of the run's first cell
    run_end = np.empty(max_runs, np.int64)  # one past its last
    parent = np.empty(max_runs, np.int64)
    reach = 1 if eight else 0  # a diagonal touch joins two runs only with 8-connectivity
    n_runs = 0
    prev_start = 0
    prev_end = 0
    n_words = (cols + 8) // 8
    edge = np.zeros(8 * n_words, np.uint8)  # 1 where a run starts or ends (one past)
    words = edge.view(np.uint64)
    for r in range(rows if cols else 0):
        row = mask[r].view(np.uint8)
        edge[0] = row[0]
        for c in range(1, cols):
            edge[c] = row[c] ^ row[c - 1]
        edge[cols] = row[cols - 1]
        cur_start = n_runs
        p = prev_start
        base = r * cols
        opened = -1
        for w in range(n_words):
            x = words[w]
            while x:
                # Each set byte holds one bit: the lowest set bit is the next transition.
                at = 8 * w + (trailing_zeros(x) >> 3)
                x &= x - np.uint64(1)
                if opened < 0:
                    opened = at
                    continue
                start = base + opened
                end = base + at
                opened = -1
                run_start[n_runs] = start
                run_end[n_runs] = end
                parent[n_runs] = n_runs
                # Runs of the row above touching columns [start - reach, end - 1 + reach].
                lo = start - cols - reach
                hi = end - 1 - cols + reach
                while p < prev_end and run_end[p] - 1 < lo:
                    p += 1
                j = p
                while j < prev_end and run_start[j] <= hi:
                    a = j
                    while parent[a] != a:
                        parent[a] = parent[parent[a]]  # path halving
                        a = parent[a]
                    b = n_runs
                    while parent[b] != b:
                        parent[b] = parent[parent[b]]
                        b = parent[b]
                    if a < b:
                        parent[b] = a
                    elif b < a:
                        parent[a] = b
                    j += 1
                n_runs += 1
        prev_start = cur_start
        prev_end = n_runs
    for i in range(n_runs):
        # Runs in raster order: a run's parent is an earlier run whose root is final.
        parent[i] = parent[parent[i]]
    return run_start, run_end, parent, n_runs


@njit(cache=True)
def label_kernel(mask, eight):  # pragma: no cover
    """Labels (int32, 0 off ``mask``), sizes and first cells of the components of ``mask``.

    ``eight``: 8-connected components, else 4-connected. Returns ``(labels, sizes, first)``
    with ``sizes[0] = 0`` and ``sizes[k]`` the cell count of label ``k``, ``first[k]`` the
    flat index (``row * cols + col``) of its first cell in raster order (``first[0] = -1``).
    The runs and their components come from :func:`_runs_kernel`.
    """
    rows, cols = mask.shape
    run_start, run_end, root, n_runs = _runs_kernel(mask, eight)
    labels = np.zeros(rows * cols, np.int32)
    run_label = np.empty(max(n_runs, 1), np.int32)
    sizes = np.zeros(n_runs + 1, np.int64)
    first = np.full(n_runs + 1, -1, np.int64)
    n = 0
    for i in range(n_runs):
        if root[i] == i:
            n += 1
            run_label[i] = n
            first[n] = run_start[i]
        else:
            run_label[i] = run_label[root[i]]  # the root is an earlier run
        k = run_label[i]
        sizes[k] += run_end[i] - run_start[i]
        labels[run_start[i] : run_end[i]] = k
    return labels.reshape(rows, cols), sizes[: n + 1].copy(), first[: n + 1].copy()


@njit(cache=True)
def drop_small_kernel(mask, min_cells):  # pragma: no cover
    """``(changed, kept)``: the cells of the components of at least ``min_cells`` cells.

    8-connected components (:func:`_runs_kernel`); ``changed`` is False when no component
    is smaller, and ``kept`` is then an empty placeholder (the caller keeps ``mask``).
    """
    rows, cols = mask.shape
    run_start, run_end, root, n_runs = _runs_kernel(mask, True)
    size = np.zeros(max(n_runs, 1), np.int64)
    for i in range(n_runs):
        size[root[i]] += run_end[i] - run_start[i]
    changed = False
    for i in range(n_runs):
        if root[i] == i and size[i] < min_cells:
            changed = True
            break
    if not changed:
        return False, np.zeros((0, 0), np.bool_)
    out = np.zeros(rows * cols, np.bool_)
    for i in range(n_runs):
        if size[root[i]] >= min_cells:
            out[run_start[i] : run_end[i]] = True
    return True, out.reshape(rows, cols)


def label(
    mask: NDArray[np.bool_], *, eight: bool = True
) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.int64]]:
    """Components of ``mask``: ``(labels, sizes, first)`` of :func:`label_kernel`.

    ``labels`` equals ``scipy.ndimage.label(mask, structure)[0]`` with the 8- (``eight``) or
    4-connected structure; the number of components is ``len(sizes) - 1``.
    """
    return label_kernel(np.ascontiguousarray(mask, dtype=np.bool_), bool(eight))


def drop_small(mask: NDArray[np.bool_], min_cells: int) -> NDArray[np.bool_]:
    """Cells of the 8-connected components of ``mask`` with at least ``min_cells`` cells.

    Returns ``mask`` itself when no component is smaller (or ``min_cells <= 1``), else a new
    array.
    """
    if min_cells <= 1:
        return mask
    changed, kept = drop_small_kernel(np.ascontiguousarray(mask, dtype=np.bool_), int(min_cells))
    return kept if changed else mask

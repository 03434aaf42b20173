"""Per-step grid kernels of the topological explorer (numba, plain arrays).

Each runs on the cells around the robot or a segment only, so that ``decide`` stays cheap on
the 32 ms steps where the explorer only follows its plan:

- :func:`mark_echoes`: the sticky layer of near sonar echoes (against specular clearing),
- :func:`expose_kernel`: exposure time of frontier cells in sight, giving up stale ones,
- :func:`frontier_count_kernel`: frontier cells in a disc (is a goal still worth it?),
- :func:`segment_blocked_kernel`: does a known obstacle come within a body radius of the
  segment ahead (has the map changed under the plan?),

and the planning kernels, each bit for bit the array code it replaced, only faster on the
paper's small grids where call overheads dominate: :func:`config_free_fast` (configuration
space), :func:`frontier_mask_kernel`, :func:`count_in_discs_kernel` (goal nodes),
:func:`fallback_pick_kernel` (the sight checks of fallback goals).

Image coordinates of :mod:`toponav.frame` throughout (``u`` column-like, ``v`` row-like,
cells); ``lo`` is the grid's log-odds array, ``echo`` the echo layer.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from numba import njit

from toponav.raycast import segment_is_clear

__all__ = [
    "config_free_fast",
    "count_in_discs_kernel",
    "expose_kernel",
    "fallback_pick_kernel",
    "frontier_count_kernel",
    "frontier_mask_kernel",
    "grid_join_kernel",
    "mark_echoes",
    "nearest_cell_kernel",
    "segment_blocked_kernel",
]


@njit(cache=True)
def mark_echoes(echo, ranges, cos_a, sin_a, theta, u, v, body_cells, res_m, range_m):  # noqa: PLR0917  # pragma: no cover
    """Mark the cell of every sonar echo in ``echo``; clear the cells under the body.

    The occupancy grid can clear a wall that sonars graze (a ray beyond the incidence limit
    returns max range and "clears" through the wall, design.md section 5). An echo, on the
    other hand, is only returned by a surface facing the sonar, so the cell one cell behind
    the echo distance along the sonar axis is kept as an obstacle for planning, until the
    robot's own body covers it (then it cannot be one). Only echoes nearer than ``range_m``
    are marked: a cone is 15 degrees wide, so a far echo from a corner beside the axis would
    land a cell or two off the surface, into a doorway.
    """
    rows, cols = echo.shape
    ct = math.cos(theta)
    st = math.sin(theta)
    for k in range(ranges.shape[0]):
        d = ranges[k]
        if d >= range_m:  # no echo, or farther than the marking range
            continue
        mx = cos_a[k] * ct - sin_a[k] * st
        my = cos_a[k] * st + sin_a[k] * ct
        # One cell past the echo distance: the nearest ray of a cone meets an oblique wall
        # before the axis does, so the axis point at the echo distance lies up to ~1 cell in
        # front of the surface (at 15 cm and the 30-degree incidence limit of a cone edge).
        t = body_cells + d / res_m + 1.0
        c = math.floor(u + t * mx)
        r = math.floor(v - t * my)
        if 0 <= r < rows and 0 <= c < cols:
            echo[r, c] = True
    b2 = body_cells * body_cells
    for r in range(
        max(math.floor(v - body_cells), 0), min(math.floor(v + body_cells), rows - 1) + 1
    ):
        for c in range(
            max(math.floor(u - body_cells), 0), min(math.floor(u + body_cells), cols - 1) + 1
        ):
            if (r + 0.5 - v) ** 2 + (c + 0.5 - u) ** 2 < b2:
                echo[r, c] = False


@njit(cache=True)
def expose_kernel(lo, echo, exposure, ignored, u, v, dr, dc, free_thr, occ_thr, dt, limit):  # noqa: PLR0917  # pragma: no cover
    """Exposure bookkeeping of :meth:`TopologicalExplorer._expose` on a window.

    Returns the number of cells newly given up.
    """
    rows, cols = lo.shape
    r0 = math.floor(v)
    c0 = math.floor(u)
    k = 0
    for i in range(dr.shape[0]):
        k = max(k, abs(dr[i]), abs(dc[i]))
    k += 2
    top = max(r0 - k, 0)
    left = max(c0 - k, 0)
    h = min(r0 + k + 1, rows) - top
    w = min(c0 + k + 1, cols) - left
    # Sight blockers: anything not known free, and echo cells grown by one (no gaps).
    blocked = np.zeros((h, w), dtype=np.bool_)
    for i in range(h):
        for j in range(w):
            if lo[top + i, left + j] >= free_thr:
                blocked[i, j] = True
            if echo[top + i, left + j]:
                for a in range(max(i - 1, 0), min(i + 2, h)):
                    for b in range(max(j - 1, 0), min(j + 2, w)):
                        blocked[a, b] = True
    added = 0
    for i in range(dr.shape[0]):
        r = r0 + dr[i]
        c = c0 + dc[i]
        if r < 1 or r >= rows - 1 or c < 1 or c >= cols - 1 or ignored[r, c]:
            continue
        val = lo[r, c]
        if val < free_thr or val > occ_thr:
            continue
        next_to_free = False
        for a in range(r - 1, r + 2):
            for b in range(c - 1, c + 2):
                if lo[a, b] < free_thr and not echo[a, b]:
                    next_to_free = True
        if not next_to_free:
            continue
        du = c + 0.5 - u
        dv = r + 0.5 - v
        length = math.sqrt(du * du + dv * dv)
        shrink = max(length - 0.75, 0.0) / length if length > 0 else 0.0
        if not segment_is_clear(
            blocked, u - left, v - top, u - left + du * shrink, v - top + dv * shrink
        ):
            continue
        exposure[r, c] += dt
        if exposure[r, c] >= limit:
            ignored[r, c] = True
            added += 1
    return added


@njit(cache=True)
def frontier_count_kernel(lo, echo, ignored, u, v, dr, dc, free_thr, occ_thr):  # noqa: PLR0917  # pragma: no cover
    """Frontier cells (unknown, next to known free, not echo, not given up) in a disc."""
    rows, cols = lo.shape
    r0 = math.floor(v)
    c0 = math.floor(u)
    count = 0
    for i in range(dr.shape[0]):
        r = r0 + dr[i]
        c = c0 + dc[i]
        if r < 1 or r >= rows - 1 or c < 1 or c >= cols - 1 or ignored[r, c] or echo[r, c]:
            continue
        if lo[r, c] < free_thr or lo[r, c] > occ_thr:
            continue
        found = False
        for a in range(r - 1, r + 2):
            for b in range(c - 1, c + 2):
                if lo[a, b] < free_thr and not echo[a, b]:
                    found = True
        if found:
            count += 1
    return count


@njit(cache=True)
def segment_blocked_kernel(lo, echo, occ_thr, u0, v0, u1, v1, radius):  # noqa: PLR0917  # pragma: no cover
    """Whether an occupied or echo cell comes within ``radius`` of the segment (cells).

    Conservative: the distance to a cell is taken from its centre minus half its diagonal.
    """
    rows, cols = lo.shape
    reach = radius + 1.0
    top = max(math.floor(min(v0, v1) - reach), 0)
    bottom = min(math.floor(max(v0, v1) + reach), rows - 1)
    left = max(math.floor(min(u0, u1) - reach), 0)
    right = min(math.floor(max(u0, u1) + reach), cols - 1)
    du = u1 - u0
    dv = v1 - v0
    ll = du * du + dv * dv
    limit = radius + 0.7071
    for r in range(top, bottom + 1):
        for c in range(left, right + 1):
            if not (lo[r, c] > occ_thr or echo[r, c]):
                continue
            pu = c + 0.5 - u0
            pv = r + 0.5 - v0
            t = 0.0 if ll == 0.0 else max(0.0, min(1.0, (pu * du + pv * dv) / ll))
            eu = pu - t * du
            ev = pv - t * dv
            if eu * eu + ev * ev < limit * limit:
                return True
    return False


def config_free_fast(blocked: np.ndarray, radius_cells: float) -> np.ndarray:
    """``toponav.world.reachability.configuration_free(blocked, radius_cells)``, bit for bit.

    The same footprint (``body_footprint``: a disc, so each of its rows is one centred run of
    cells), dilated by one numba pass over row-wise distances to the nearest blocked cell
    instead of scipy's generic binary dilation: about 10x faster on the paper's small grids,
    where the explorer computes it up to three times per decision.
    """
    from toponav.world.reachability import body_footprint  # noqa: PLC0415

    footprint = body_footprint(radius_cells)
    widths = footprint.sum(axis=1).astype(np.int64)
    rows = np.flatnonzero(widths)  # the outer rows of the footprint array may be empty
    k = int(rows[-1]) - footprint.shape[0] // 2
    half = (widths[rows] - 1) // 2
    return _config_free_kernel(np.ascontiguousarray(blocked, dtype=np.bool_), half, k)


@njit(cache=True)
def _config_free_kernel(blocked, half, k):  # pragma: no cover
    """Cells whose footprint (row ``dr`` spans ``c +- half[dr + k]``) meets no blocked cell.

    Outside the raster counts as blocked (the body cannot leave the map).
    """
    rows, cols = blocked.shape
    # hdist[r, c]: distance along the row to the nearest blocked cell or the raster's edge.
    hdist = np.empty((rows, cols), np.int64)
    for r in range(rows):
        last = -1  # the column left of the raster is blocked
        for c in range(cols):
            if blocked[r, c]:
                last = c
            hdist[r, c] = c - last
        last = cols
        for c in range(cols - 1, -1, -1):
            if blocked[r, c]:
                last = c
            hdist[r, c] = min(hdist[r, c], last - c)
    out = np.empty((rows, cols), np.bool_)
    for r in range(rows):
        if r < k or r >= rows - k:
            out[r, :] = False  # the footprint reaches outside the raster
            continue
        for c in range(cols):
            ok = True
            for dr in range(-k, k + 1):
                if hdist[r + dr, c] <= half[dr + k]:
                    ok = False
                    break
            out[r, c] = ok
    return out


@njit(cache=True)
def fallback_pick_kernel(rows, cols, lab, order, ir, ic, blocked, tries):  # noqa: PLR0917  # pragma: no cover
    """The target choice loop of :func:`toponav.explore.graph_nav.fallback_targets`.

    Candidates ``order`` (sorted by piece label, then distance to C-space): for each piece,
    the first of its ``tries`` nearest cells whose nearest C-space cell ``(ir, ic)`` sees it
    (the segment from that cell's centre to 0.75 cells short of the frontier cell crosses no
    ``blocked`` cell). Returns ``(n, 3)`` rows ``(target row, target col, label)``.
    """
    out = np.empty((order.shape[0], 3), np.int64)
    n = 0
    tried = 0
    done_label = 0
    prev = 0
    for j in range(order.shape[0]):
        i = order[j]
        k = lab[i]
        if k != prev:
            prev = k
            tried = 0
        if k == done_label or tried >= tries:
            continue
        tried += 1
        r = rows[i]
        c = cols[i]
        tr = ir[i]
        tc = ic[i]
        du = c - tc
        dv = r - tr
        length = math.hypot(du, dv)
        shrink = max(length - 0.75, 0.0) / length if length > 0 else 0.0
        if not segment_is_clear(
            blocked, tc + 0.5, tr + 0.5, tc + 0.5 + du * shrink, tr + 0.5 + dv * shrink
        ):
            continue
        out[n, 0] = tr
        out[n, 1] = tc
        out[n, 2] = k
        n += 1
        done_label = k
    return out[:n]


@njit(cache=True)
def count_in_discs_kernel(mask, r0, c0, k, dr, dc):  # noqa: PLR0917  # pragma: no cover
    """``mask`` cells at offsets ``(dr, dc)`` (a disc of radius ``< k + 1``) around each point.

    A summed-area table gives the count of the ``(2k + 1)^2`` bounding square first; only
    points whose square holds a cell pay for the disc.
    """
    rows, cols = mask.shape
    counts = np.zeros(r0.shape[0], np.int64)
    table = np.zeros((rows + 1, cols + 1), np.int64)
    for r in range(rows):
        run = 0
        for c in range(cols):
            run += mask[r, c]
            table[r + 1, c + 1] = table[r, c + 1] + run
    for i in range(r0.shape[0]):
        r = r0[i]
        c = c0[i]
        top = max(r - k, 0)
        bottom = min(r + k + 1, rows)
        left = max(c - k, 0)
        right = min(c + k + 1, cols)
        if top >= bottom or left >= right:
            continue
        square = table[bottom, right] - table[top, right] - table[bottom, left] + table[top, left]
        if square == 0:
            continue
        n = 0
        for j in range(dr.shape[0]):
            rr = r + dr[j]
            cc = c + dc[j]
            if 0 <= rr < rows and 0 <= cc < cols and mask[rr, cc]:
                n += 1
        counts[i] = n
    return counts


@njit(cache=True)
def frontier_mask_kernel(free, unknown, ignored, min_piece):  # pragma: no cover
    """Frontier cells (:func:`toponav.explore.graph_nav.frontier_mask`) in one pass.

    Unknown, not ignored cells 8-adjacent to a free cell, in 8-connected pieces of at least
    ``min_piece`` cells (each piece flooded once from its first cell in raster order).
    """
    rows, cols = free.shape
    mask = np.zeros((rows, cols), np.bool_)
    n = 0
    for r in range(rows):
        for c in range(cols):
            if not unknown[r, c] or ignored[r, c]:
                continue
            near = False
            for a in range(max(r - 1, 0), min(r + 2, rows)):
                for b in range(max(c - 1, 0), min(c + 2, cols)):
                    if free[a, b]:
                        near = True
            if near:
                mask[r, c] = True
                n += 1
    if min_piece <= 1 or n == 0:
        return mask
    seen = np.zeros((rows, cols), np.bool_)
    stack = np.empty(n, np.int64)
    piece = np.empty(n, np.int64)
    for r in range(rows):
        for c in range(cols):
            if not mask[r, c] or seen[r, c]:
                continue
            seen[r, c] = True
            stack[0] = r * cols + c
            top = 1
            size = 0
            while top > 0:
                top -= 1
                i = stack[top]
                piece[size] = i
                size += 1
                pr = i // cols
                pc = i - pr * cols
                for a in range(max(pr - 1, 0), min(pr + 2, rows)):
                    for b in range(max(pc - 1, 0), min(pc + 2, cols)):
                        if mask[a, b] and not seen[a, b]:
                            seen[a, b] = True
                            stack[top] = a * cols + b
                            top += 1
            if size < min_piece:
                for j in range(size):
                    i = piece[j]
                    mask[i // cols, i - (i // cols) * cols] = False
    return mask


@njit(cache=True)
def grid_join_kernel(config, node_at, r0, c0):  # pragma: no cover
    """Shortest 8-connected path in ``config`` from ``(r0, c0)`` to the nearest node cell.

    Dijkstra (steps of 1 and sqrt 2 cells, ties to the smaller flat index) stops at the
    first cell with ``node_at > 0``; the cell path is then pulled taut: from each corner, the
    farthest later path cell in straight sight (exact traversal of ``~config``) is the next.
    Returns ``(node index or -1, corners (K, 2) [row, col] from the point to the node)``.
    """
    rows, cols = config.shape
    n = rows * cols
    dist = np.full(n, np.inf)
    prev = np.full(n, -1, np.int64)
    done = np.zeros(n, np.bool_)
    start = r0 * cols + c0
    dist[start] = 0.0
    heap = [(0.0, start)]
    goal = -1
    diag = math.sqrt(2.0)
    while len(heap) > 0:
        d, i = heapq.heappop(heap)
        if done[i]:
            continue
        done[i] = True
        r = i // cols
        c = i - r * cols
        if node_at[r, c] > 0:
            goal = i
            break
        for a in range(max(r - 1, 0), min(r + 2, rows)):
            for b in range(max(c - 1, 0), min(c + 2, cols)):
                j = a * cols + b
                if j == i or done[j] or not config[a, b]:
                    continue
                nd = d + (diag if a != r and b != c else 1.0)
                if nd < dist[j]:
                    dist[j] = nd
                    prev[j] = i
                    heapq.heappush(heap, (nd, j))
    if goal < 0:
        return -1, np.zeros((0, 2), np.int64)
    count = 0
    j = goal
    while j >= 0:
        count += 1
        j = prev[j]
    cells = np.empty((count, 2), np.int64)
    j = goal
    for k in range(count - 1, -1, -1):  # from the point to the node
        cells[k, 0] = j // cols
        cells[k, 1] = j - (j // cols) * cols
        j = prev[j]
    blocked = ~config
    corners = np.empty((count, 2), np.int64)
    corners[0] = cells[0]
    m = 1
    i = 0
    while i < count - 1:
        j = count - 1
        ar = corners[m - 1, 0]
        ac = corners[m - 1, 1]
        while j > i + 1 and not segment_is_clear(
            blocked, ac + 0.5, ar + 0.5, cells[j, 1] + 0.5, cells[j, 0] + 0.5
        ):
            j -= 1
        corners[m] = cells[j]
        m += 1
        i = j
    return node_at[goal // cols, goal - (goal // cols) * cols] - 1, corners[:m]


@njit(cache=True)
def nearest_cell_kernel(mask, rows_q, cols_q, limit):  # pragma: no cover
    """Nearest ``mask`` cell (Euclidean, centre to centre) of each query cell, within ``limit``.

    Square rings of growing Chebyshev radius ``k`` (every cell of ring ``k`` is at least
    ``k`` away), until ``k`` exceeds the best distance or ``limit``; ties go to the smaller
    column, then the smaller row: the cell ``scipy.ndimage.distance_transform_edt`` returns
    (checked on random masks), so fallback targets stay those of the distance transform.
    Returns ``(distance, row, col)`` arrays; ``inf, -1, -1`` where no cell lies within
    Chebyshev distance ``limit`` (a result may still be farther than ``limit``: callers
    filter on the distance).
    """
    rows, cols = mask.shape
    nq = rows_q.shape[0]
    out_d = np.full(nq, np.inf)
    out_r = np.full(nq, -1, np.int64)
    out_c = np.full(nq, -1, np.int64)
    for q in range(nq):
        r0 = rows_q[q]
        c0 = cols_q[q]
        best2 = np.inf
        k = 0
        while k <= limit and k * k <= best2:
            for dr in range(-k, k + 1):
                r = r0 + dr
                if r < 0 or r >= rows:
                    continue
                step = 1 if dr in (-k, k) else max(2 * k, 1)
                for dc in range(-k, k + 1, step):
                    c = c0 + dc
                    if 0 <= c < cols and mask[r, c]:
                        d2 = dr * dr + dc * dc
                        if d2 < best2 or (
                            d2 == best2 and (c < out_c[q] or (c == out_c[q] and r < out_r[q]))
                        ):
                            best2 = d2
                            out_r[q] = r
                            out_c[q] = c
            k += 1
        if best2 < np.inf:
            out_d[q] = math.sqrt(best2)
    return out_d, out_r, out_c

"""Thinning of the free space to a one-pixel-wide skeleton (Szabo, Algorithm 1).

The published rule (Hilditch-type, after Jain 1989) deletes a foreground pixel ``P1`` when

- ``2 <= NZ(P1) <= 6`` (non-zero neighbours),
- ``Z0(P1) = 1`` (zero-to-nonzero transitions in ``P2, P3, ..., P9, P2``),
- ``P2 * P4 * P8 = 0`` or ``Z0(P2) != 1``,
- ``P2 * P4 * P6 = 0`` or ``Z0(P4) != 1``,

evaluated for all pixels of a pass on the image as it was at the start of the pass.
Neighbours are labelled counter-clockwise as in the paper, starting north:
``P2 = N, P3 = NW, P4 = W, P5 = SW, P6 = S, P7 = SE, P8 = E, P9 = NE`` (image rows grow
downwards, so "north" is row - 1).

Applied fully in parallel, that rule is not topology-preserving: every pixel of a 2 x 2 block
satisfies it, so an empty room (a region without holes) shrinks to nothing, and 2-pixel-thick
staircases survive. Three documented steps make it usable:

1. **Guarded parallel deletion.** Candidates are *marked* in parallel with the published rule;
   each marked pixel is then deleted only if it is still deletable (``Z0 = 1`` and
   ``2 <= NZ <= 6``) in the current image. Such a pixel is a simple point for the
   (foreground 8, background 4) connectivity pair, so every deletion keeps the number of
   8-connected components and of 4-connected holes; a region never vanishes (its last pixels
   have ``NZ < 2``) and an empty room ends as its medial line or centre point. The guard
   also keeps *tips* (``NZ = 2``, the two neighbours touching, one diagonal): the published
   rule erodes a diagonal strand two pixels wide from its tip, pass after pass, so a
   region without holes (two rooms and a diagonal corridor) would shrink to a few pixels.
2. **One pixel wide.** After the passes converge, remaining pixels that are simple (one
   8-connected run of neighbours, a 4-adjacent background pixel) are deleted sequentially
   when they are a staircase corner or a 2-pixel tip (``NZ = 2``: ``Z0 = 2`` yet 8-simple)
   or belong to a 2 x 2 block, until none is left. The result is one pixel wide: no
   staircase pixel can go without changing connectivity, and a 2 x 2 block remains only
   where each of its pixels is needed for connectivity (four branches meeting).
3. **Work where the pixels are.** Each pass visits only a list of border pixels; the next list
   is the foreground within the 5 x 5 window of a deleted pixel (the rule reads ``Z0(P2)`` and
   ``Z0(P4)``, two pixels away), so a whole run costs O(free cells), not O(passes x image).

Reference: A. K. Jain, *Fundamentals of Digital Image Processing*, Prentice Hall 1989, 9.9;
C. J. Hilditch, "Linear skeletons from square cupboards", Machine Intelligence 4, 1969.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from toponav.errors import InvalidParameterError

# Offsets (drow, dcol) of P2..P9, counter-clockwise from north (the paper's labelling).
NEIGHBOUR_OFFSETS = np.array(
    [(-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1)], dtype=np.int64
)
_PAD = 2  # the rule reads pixels two away (the neighbours of P2 and P4)


def _neighbour_tables() -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Lookup tables indexed by the 8-bit neighbour code (bit k set <=> P(k+2) non-zero).

    Returns NZ, Z0 (the paper's transition count), GUARD (still deletable when its turn comes
    in a pass: ``2 <= NZ <= 6``, ``Z0 = 1``, not a tip) and REMOVABLE (deleted by the
    one-pixel-wide step).
    """
    nz = np.zeros(256, np.int64)
    z0 = np.zeros(256, np.int64)
    guard = np.zeros(256, np.bool_)
    removable = np.zeros(256, np.bool_)
    offs = [tuple(o) for o in NEIGHBOUR_OFFSETS]
    for code in range(256):
        bits = [(code >> k) & 1 for k in range(8)]
        nz[code] = sum(bits)
        z0[code] = sum(1 for k in range(8) if bits[k] == 0 and bits[(k + 1) % 8] == 1)
        # 8-components among the set neighbours (union-find on at most 8 positions).
        parent = list(range(8))

        def find(i: int, parent: list[int] = parent) -> int:
            while parent[i] != i:
                i = parent[i]
            return i

        on = [k for k in range(8) if bits[k]]
        for i in on:
            for j in on:
                if i < j and max(abs(offs[i][0] - offs[j][0]), abs(offs[i][1] - offs[j][1])) == 1:
                    parent[find(i)] = find(j)
        components = len({find(k) for k in on})
        n4 = sum(bits[k] for k in (0, 2, 4, 6))
        simple = components == 1 and n4 < 4
        # A tip: two touching neighbours, one of them diagonal; it ends a strand. The
        # published rule deletes it, and the next pixel of a diagonal strand two pixels wide
        # is a tip again, pass after pass: two rooms joined by a diagonal corridor would thin
        # to a few pixels. The guard keeps tips as end points.
        tip = nz[code] == 2 and n4 == 1
        guard[code] = 2 <= nz[code] <= 6 and z0[code] == 1 and not tip
        # 2 x 2 windows through P1: (N, NW, W), (W, SW, S), (S, SE, E), (E, NE, N).
        block = any(bits[a] and bits[b] and bits[c] for a, b, c in ((0, 1, 2), (2, 3, 4),
                                                                    (4, 5, 6), (6, 7, 0)))
        # The one-pixel-wide step removes simple pixels with exactly two 4-neighbours (the
        # corners of staircases, ``Z0 = 2`` yet 8-simple) and simple pixels of 2 x 2 blocks.
        # Simple pixels with three 4-neighbours (the centre of a T's bar) stay, so a T keeps
        # its junction on the bar instead of being cut into a Y. Tips (two touching
        # neighbours, one diagonal) stay: removing them would eat a strand from its end.
        removable[code] = simple and nz[code] >= 2 and (n4 == 2 or block)
    return nz, z0, guard, removable


_NZ, _Z0, _GUARD, _REMOVABLE = _neighbour_tables()


@njit(cache=True, inline="always")
def _code(img, flat, step):
    """8-bit neighbour code of the pixel at flat index ``flat`` (row stride ``step``)."""
    c = 0
    if img[flat - step]:
        c |= 1
    if img[flat - step - 1]:
        c |= 2
    if img[flat - 1]:
        c |= 4
    if img[flat + step - 1]:
        c |= 8
    if img[flat + step]:
        c |= 16
    if img[flat + step + 1]:
        c |= 32
    if img[flat + 1]:
        c |= 64
    if img[flat - step + 1]:
        c |= 128
    return c


@njit(cache=True, inline="always")
def _clear(img, codes, f, step):
    """Delete pixel ``f``: clear it and its bit in the neighbour codes of its 8 neighbours.

    The neighbour at bit ``k`` of ``f`` sees ``f`` at bit ``(k + 4) % 8``.
    """
    img[f] = 0
    codes[f - step] &= ~np.uint8(16)
    codes[f - step - 1] &= ~np.uint8(32)
    codes[f - 1] &= ~np.uint8(64)
    codes[f + step - 1] &= ~np.uint8(128)
    codes[f + step] &= ~np.uint8(1)
    codes[f + step + 1] &= ~np.uint8(2)
    codes[f + 1] &= ~np.uint8(4)
    codes[f - step + 1] &= ~np.uint8(8)


@njit(cache=True, inline="always")
def _marks(codes, f, step, nz_t, z0_t):
    """The published rule (the paper's four conditions) on pixel ``f``'s current codes."""
    code = codes[f]
    nz = nz_t[code]
    if nz < 2 or nz > 6 or z0_t[code] != 1:
        return False
    p2 = code & 1
    p4 = (code >> 2) & 1
    p6 = (code >> 4) & 1
    p8 = (code >> 6) & 1
    if p2 and p4 and p8 and z0_t[codes[f - step]] == 1:
        return False
    return not (p2 and p4 and p6 and z0_t[codes[f - 1]] == 1)


@njit(cache=True)
def _thin_kernel(img, step, guarded, nz_t, z0_t, guard_t, removable_t):  # noqa: PLR0917
    """Algorithm 1 on a flat, zero-padded uint8 image, in place; returns the pass count.

    The neighbour code of every foreground pixel is kept up to date as pixels are deleted
    (8 bit updates per deletion), so each test reads one code instead of eight pixels.
    The image only changes in the deletion step, so the marks of the next pass are taken
    right after it, in the order the pixels to test are found.
    """
    n = img.size
    codes = np.zeros(n, np.uint8)
    stamp = np.zeros(n, np.int32)
    # At most one entry per foreground pixel; the image holds fewer than n.
    marked = np.empty(n, np.int64)
    deleted = np.empty(n, np.int64)
    # The first pass tests every foreground pixel with NZ <= 6, in raster order. The test
    # reads the codes of the pixel, its north and its west neighbour, all made by then.
    count = 0
    n_marked = 0
    for f in range(n):
        if img[f]:
            codes[f] = _code(img, f, step)
            if nz_t[codes[f]] <= 6:
                count += 1
                if _marks(codes, f, step, nz_t, z0_t):
                    marked[n_marked] = f
                    n_marked += 1
    passes = 0
    while count > 0:
        passes += 1
        if n_marked == 0:
            break
        # Deletion; the guard keeps only pixels still simple in the current image.
        n_deleted = 0
        for i in range(n_marked):
            f = marked[i]
            if guarded and not guard_t[codes[f]]:
                continue
            _clear(img, codes, f, step)
            deleted[n_deleted] = f
            n_deleted += 1
        # Next pass: the pixels whose test reads a deleted pixel. P reads its 3 x 3 window
        # and those of P2 (north) and P4 (west), so a deletion at D affects P in
        # D + {rows -1..1, cols -1..2} union D + {rows -1..2, cols -1..1} (15 pixels).
        # Parallel marking: the image does not change until the next deletion step, so
        # each pixel found is tested at once (reading the image as the next pass starts).
        count = 0
        n_marked = 0
        for i in range(n_deleted):
            f = deleted[i]
            for dr in range(-1, 3):
                base = f + dr * step
                for dc in range(-1, 3):
                    if dr == 2 and dc == 2:
                        continue
                    g = base + dc
                    if img[g] and stamp[g] != passes:
                        stamp[g] = passes
                        count += 1
                        if _marks(codes, g, step, nz_t, z0_t):
                            marked[n_marked] = g
                            n_marked += 1
    if guarded:
        _irreducible(img, codes, step, removable_t)
    return passes


@njit(cache=True)
def _irreducible(img, codes, step, removable_t):
    """Delete, sequentially, removable pixels (``removable_t``) until none is left.

    ``codes`` holds the neighbour code of every foreground pixel and is kept up to date.
    """
    n = img.size
    # A pixel is queued at most once at a time, so a ring buffer of n entries suffices.
    size = n
    queue = np.empty(size, np.int64)
    queued = np.zeros(n, np.bool_)
    head = 0
    tail = 0
    for f in range(n):
        if img[f]:
            queue[tail] = f
            queued[f] = True
            tail += 1
    while head < tail:
        f = queue[head % size]
        head += 1
        queued[f] = False
        if not img[f]:
            continue
        if removable_t[codes[f]]:
            _clear(img, codes, f, step)
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    g = f + dr * step + dc
                    if img[g] and not queued[g]:
                        queued[g] = True
                        queue[tail % size] = g
                        tail += 1


def _validate(free: ArrayLike) -> NDArray[np.bool_]:
    arr = np.asarray(free)
    if arr.ndim != 2:
        raise InvalidParameterError(f"free must be a 2-D array, got shape {arr.shape}")
    if arr.dtype != np.bool_:
        raise InvalidParameterError(f"free must be a boolean array, got dtype {arr.dtype}")
    return arr


def _run(free: NDArray[np.bool_], guarded: bool) -> tuple[NDArray[np.bool_], int]:
    rows, cols = free.shape
    padded = np.zeros((rows + 2 * _PAD, cols + 2 * _PAD), np.uint8)
    padded[_PAD:-_PAD, _PAD:-_PAD] = free
    flat = padded.reshape(-1)
    passes = _thin_kernel(flat, padded.shape[1], guarded, _NZ, _Z0, _GUARD, _REMOVABLE)
    return padded[_PAD:-_PAD, _PAD:-_PAD].view(np.bool_).copy(), int(passes)


def thin(free: ArrayLike) -> NDArray[np.bool_]:
    """One-pixel-wide, topology-preserving skeleton of a boolean mask (Algorithm 1, fixed).

    Parameters
    ----------
    free : array_like of bool, shape (rows, cols)
        True on the cells to thin (the free space). Not modified. Cells outside the array
        count as background.

    Returns
    -------
    ndarray of bool
        The skeleton: a subset of ``free`` with the same number of 8-connected components and
        of 4-connected holes, in which every pixel is an end point or is needed for
        connectivity (no staircase corner, no removable 2 x 2 block).

    Examples
    --------
    >>> import numpy as np
    >>> room = np.ones((5, 9), bool)
    >>> int(thin(room).sum()) > 0   # the published rule would erase the empty room
    True
    """
    return _run(_validate(free), True)[0]


def thin_passes(free: ArrayLike) -> tuple[NDArray[np.bool_], int]:
    """:func:`thin`, also returning the number of parallel passes Algorithm 1 took."""
    return _run(_validate(free), True)


def thin_published(free: ArrayLike) -> NDArray[np.bool_]:
    """Algorithm 1 exactly as published: parallel passes, no guard, no irreducibility step.

    Kept for comparison and for the regression tests of its defects (an empty room vanishes,
    2-pixel staircases remain).
    """
    return _run(_validate(free), False)[0]

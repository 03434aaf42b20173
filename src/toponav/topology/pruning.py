"""Pruning of the chain graph: spurs, and tips that run into unexplored space.

The paper (section 3.3) prunes "especially near to unexplored regions": a robot sent to an end
node next to unknown cells could run into a wall it has not seen. Here pruning works on the
chains (pixel paths) *before* splitting, so that two chains joined at a former junction are
re-split, and every final segment is checked against the free space.

- **Spurs**: a chain from an end node (degree 1) to a junction (degree >= 3) is removed when it
  is no longer than ``prune_length_m``, or than ``spur_clearance_ratio`` times the difference
  of the corridor half-widths (exact Euclidean distance to the nearest blocked cell) at its
  junction and at its tip. A branch into a corner of angle ``a`` has length
  ``(h_junction - h_tip) / sin(a / 2)`` (1.41x for a right angle), a branch into a wall bump
  less; a real side corridor keeps its half-width to its end and is never cut this way.
  All spurs of a round go at once; junctions left with two chains are merged away; rounds
  repeat until nothing changes.
- **Unknown**: the tip of a chain ending in an end node is cut back to the first pixel at least
  ``unknown_margin_m`` from any unknown cell; a leaf chain lying wholly within the margin is
  removed (or, if it is its component's only chain, reduced to its pixel farthest from the
  unknown).

- **Small loops**: of two chains joining the same nodes around holes all smaller than
  ``min_hole_m2`` (noise specks of SLAM maps), the longer goes; so does a self-loop hung on a
  junction around such a hole. Splitting would otherwise add nodes around every speck.

Spur and unknown pruning only remove leaf chains, loop pruning only one chain of a loop, and a
junction node always stays, so pruning never disconnects a graph component nor removes one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

_SQRT2 = float(np.sqrt(2.0))


@njit(cache=True)
def _length_kernel(path):
    total = 0.0
    for i in range(path.shape[0] - 1):
        dr = abs(path[i + 1, 0] - path[i, 0])
        dc = abs(path[i + 1, 1] - path[i, 1])
        lo = min(dr, dc)
        total += max(dr, dc) - lo + _SQRT2 * lo
    return total


@njit(cache=True)
def _lengths_kernel(allp, offsets):
    out = np.empty(offsets.size - 1, np.float64)
    for i in range(offsets.size - 1):
        out[i] = _length_kernel(allp[offsets[i] : offsets[i + 1]])
    return out


def path_length_cells(path: NDArray[np.int64]) -> float:
    """Length of a pixel path in cells (steps of 1 or sqrt(2) between successive pixels)."""
    return float(_length_kernel(np.asarray(path, dtype=np.int64)))


def path_lengths_cells(paths: list[NDArray[np.int64]]) -> list[float]:
    """:func:`path_length_cells` of each path (the same floats), in one kernel call."""
    if not paths:
        return []
    offsets = np.zeros(len(paths) + 1, np.int64)
    np.cumsum([len(p) for p in paths], out=offsets[1:])
    allp = np.concatenate(paths).astype(np.int64, copy=False).reshape(-1, 2)
    return _lengths_kernel(allp, offsets).tolist()


@njit(cache=True, inline="always")
def _side_best(mask, fixed, lo, hi, centre, row, off2, best):  # noqa: PLR0917
    """``best`` lowered to the squared distance of the nearest True of one side of a ring.

    The side is row ``fixed`` (``row``) or column ``fixed``, cells ``lo..hi`` along it;
    ``centre`` is the query's coordinate along the side, ``off2`` its squared offset across.
    """
    for i in range(lo, hi + 1):
        if mask[fixed, i] if row else mask[i, fixed]:
            d2 = off2 + (i - centre) * (i - centre)
            if best < 0 or d2 < best:
                best = d2
    return best


@njit(cache=True)
def _ring_distance(mask, rows_q, cols_q, border, cap):
    """Exact distance (cells) from each query cell to the nearest True cell, by square rings.

    Every cell of ring ``k`` (Chebyshev distance ``k``) is at least ``k`` away, so the search
    stops once ``k`` exceeds the best distance found (or ``cap``: beyond it, ``inf``); cost
    O(distance^2) per query. Squared distances are integers; the one square root at the end
    gives the same float as the smallest of the cells' roots. A ring reaching outside the
    raster (with ``border``) has an outside cell straight above, below or beside the query.
    """
    rows, cols = mask.shape
    out = np.empty(rows_q.size, np.float64)
    limit = min(rows + cols + 2, cap)
    for q in range(rows_q.size):
        r0 = rows_q[q]
        c0 = cols_q[q]
        best = -1  # squared distance; -1: nothing found yet
        k = 0
        while k <= limit and (best < 0 or k * k <= best):
            top = r0 - k
            bottom = r0 + k
            left = c0 - k
            right = c0 + k
            k2 = k * k
            outside = top < 0 or bottom >= rows or left < 0 or right >= cols
            if border and outside and (best < 0 or k2 < best):
                best = k2
            c_lo = max(left, 0)
            c_hi = min(right, cols - 1)
            if top >= 0:
                best = _side_best(mask, top, c_lo, c_hi, c0, True, k2, best)
            if k > 0:
                if bottom < rows:
                    best = _side_best(mask, bottom, c_lo, c_hi, c0, True, k2, best)
                r_lo = max(top + 1, 0)
                r_hi = min(bottom - 1, rows - 1)
                if left >= 0:
                    best = _side_best(mask, left, r_lo, r_hi, r0, False, k2, best)
                if right < cols:
                    best = _side_best(mask, right, r_lo, r_hi, r0, False, k2, best)
            k += 1
        out[q] = np.inf if best < 0 else math.sqrt(best)
    return out


def clearance_cells(
    mask: NDArray[np.bool_], query_rc: NDArray, *, border: bool, cap_cells: float = np.inf
) -> NDArray[np.float64]:
    """Exact Euclidean distance (cells, centre to centre) from query cells to the nearest True.

    With ``border`` the cells outside the raster count as True. Distances beyond
    ``cap_cells`` (and when nothing is True) are ``inf``. Cheap for queries near their nearest
    True cell (junction half-widths, tips near unknown space).
    """
    q = np.asarray(query_rc, dtype=np.int64).reshape(-1, 2)
    cap = int(min(math.ceil(cap_cells), 2**62)) if math.isfinite(cap_cells) else 2**62
    d = _ring_distance(np.ascontiguousarray(mask, dtype=np.bool_),
                       np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1]), border, cap)
    d[d > cap_cells] = np.inf
    return d


@dataclass
class ChainGraph:
    """Mutable working graph of chains; private to the topology package's pipeline.

    ``paths[e]`` always starts at ``node_rc[src[e]]`` and ends at ``node_rc[dst[e]]``.
    """

    node_rc: dict[int, tuple[int, int]]
    node_ring: set[int]
    edges: dict[int, list] = field(default_factory=dict)  # eid -> [src, dst, path]
    incident: dict[int, list[int]] = field(default_factory=dict)
    next_id: int = 0

    @classmethod
    def from_chains(cls, chains) -> ChainGraph:
        """Working copy of :class:`toponav.topology.chaining.Chains`, paths end at node pixels."""
        rc = {i: (r, c) for i, (r, c) in enumerate(chains.node_rc.tolist())}
        ring = {i for i, k in enumerate(chains.node_kind.tolist()) if k == 2}
        g = cls(node_rc=rc, node_ring=ring)
        for i in rc:
            g.incident[i] = []
        if chains.anchored_paths is not None:
            # Routed by the chaining kernel already.
            for a, b, path in zip(
                chains.src.tolist(), chains.dst.tolist(), chains.anchored_paths, strict=True
            ):
                g.add_edge(a, b, path, anchored=True)
            return g
        for a, b, raw in zip(chains.src.tolist(), chains.dst.tolist(), chains.paths, strict=True):
            # Route the chain's ends through their junction clusters to the node pixels
            # (the routes end at the nodes' own pixels, so the path is anchored).
            r0, c0 = int(raw[0, 0]), int(raw[0, 1])
            r1, c1 = int(raw[-1, 0]), int(raw[-1, 1])
            path = raw
            if (r0, c0) != rc[a] or (r1, c1) != rc[b]:
                head = chains.route_to_node(r0, c0)
                tail = chains.route_to_node(r1, c1)
                path = np.concatenate([head[::-1], raw[1:-1], tail])
            g.add_edge(a, b, path, anchored=True)
        return g

    def add_edge(self, a: int, b: int, path: NDArray[np.int64], *, anchored: bool = False) -> None:
        """Add a chain, anchoring its ends at the node pixels (``anchored``: they are)."""
        if not anchored:
            ra = self.node_rc[a]
            rb = self.node_rc[b]
            if (int(path[0, 0]), int(path[0, 1])) != ra:
                path = np.concatenate([np.array([ra], np.int64), path])
            if (int(path[-1, 0]), int(path[-1, 1])) != rb:
                path = np.concatenate([path, np.array([rb], np.int64)])
        eid = self.next_id
        self.next_id += 1
        self.edges[eid] = [a, b, path]
        self.incident[a].append(eid)
        self.incident[b].append(eid)

    def remove_edge(self, eid: int) -> None:
        """Remove a chain (its end nodes stay)."""
        a, b, _ = self.edges.pop(eid)
        self.incident[a].remove(eid)
        self.incident[b].remove(eid)

    def degree(self, n: int) -> int:
        """Number of chain ends at a node (a self-loop counts twice)."""
        return len(self.incident[n])

    def remove_node(self, n: int) -> None:
        """Remove a node without chains."""
        del self.node_rc[n]
        del self.incident[n]
        self.node_ring.discard(n)

    def oriented(self, eid: int, start: int) -> NDArray[np.int64]:
        """Path of a chain read from node ``start``."""
        a, _, path = self.edges[eid]
        return path if a == start else path[::-1]

    def merge_degree_two(self, candidates: set[int] | None = None) -> None:
        """Join the two chains of every node with exactly two distinct chains.

        Only ``candidates`` (default: every node) are looked at; a merge can only create a
        new degree-2 node at the far ends, which are not degree 2 themselves after it.
        """
        todo = sorted(self.node_rc) if candidates is None else sorted(candidates)
        for n in todo:
            inc = self.incident.get(n)
            if inc is None or len(inc) != 2 or inc[0] == inc[1]:
                continue
            e1, e2 = inc
            p1 = self.oriented(e1, n)[::-1]  # ... -> n
            p2 = self.oriented(e2, n)  # n -> ...
            a = self.other(e1, n)
            b = self.other(e2, n)
            self.remove_edge(e1)
            self.remove_edge(e2)
            self.remove_node(n)
            # Both chains are anchored, so their join runs from a's pixel to b's.
            self.add_edge(a, b, np.concatenate([p1, p2[1:]]), anchored=True)
            if a == b:
                self.node_ring.add(a)

    def other(self, eid: int, n: int) -> int:
        """The end of chain ``eid`` that is not ``n`` (``n`` for a self-loop)."""
        a, b, _ = self.edges[eid]
        return b if a == n else a


def prune_spurs(
    g: ChainGraph,
    blocked: NDArray[np.bool_],
    *,
    prune_length_cells: float,
    spur_clearance_ratio: float,
    max_rounds: int = 100,
) -> int:
    """Remove spurs until stable (see the module docstring); returns the number removed."""
    removed = 0
    # A spur kept in one round is kept in every later one: while it exists its tip, junction
    # and path stay the same (a merge at its junction replaces it by a new chain).
    kept: set[int] = set()
    for _ in range(max_rounds):
        spurs = []
        junctions = []
        tips = []
        deg = {n: len(inc) for n, inc in g.incident.items()}
        for eid, (a, b, path) in g.edges.items():
            if a == b or eid in kept:
                continue
            da, db = deg[a], deg[b]
            if da == 1 and db >= 3:
                spurs.append((eid, a, b, path))
                junctions.append(g.node_rc[b])
                tips.append(g.node_rc[a])
            elif db == 1 and da >= 3:
                spurs.append((eid, b, a, path))
                junctions.append(g.node_rc[a])
                tips.append(g.node_rc[b])
        if not spurs:
            break
        half = clearance_cells(blocked, np.array(junctions + tips), border=True)
        # How far the junction's disc reaches beyond the tip's: a spur no longer than
        # ``ratio`` times that only runs into a corner or a bump the disc already explains.
        reach = np.maximum(half[: len(spurs)] - half[len(spurs) :], 0.0).tolist()
        lengths = path_lengths_cells([path for _, _, _, path in spurs])
        cut = []
        for (eid, tip, _, _), r, length in zip(spurs, reach, lengths, strict=True):
            if length <= max(prune_length_cells, spur_clearance_ratio * r):
                cut.append((eid, tip))
            else:
                kept.add(eid)
        if not cut:
            break
        touched = set()
        incident = g.incident
        for eid, tip in cut:
            # g.other, g.remove_edge and g.remove_node, inline (a spur is no self-loop).
            a, b, _ = g.edges.pop(eid)
            touched.add(b if a == tip else a)
            incident[a].remove(eid)
            incident[b].remove(eid)
            del g.node_rc[tip]
            del incident[tip]
            g.node_ring.discard(tip)
        # The first round looks at every node (chaining can leave a junction with two chains).
        g.merge_degree_two(touched if removed else None)
        removed += len(cut)
    return removed


def prune_unknown(
    g: ChainGraph, unknown: NDArray[np.bool_], *, margin_cells: float, max_rounds: int = 100
) -> int:
    """Cut leaf chains back from unknown cells (see the module docstring); returns cuts made."""
    if not unknown.any():
        return 0
    changes = 0
    cap = margin_cells + 1.0
    for _ in range(max_rounds):
        changed = False
        leaves = [n for n, inc in g.incident.items() if len(inc) == 1]
        if leaves:
            tip_rc = np.array([g.node_rc[n] for n in leaves], np.int64)
            near = clearance_cells(unknown, tip_rc, border=False, cap_cells=cap) < margin_cells
            leaves = [n for n, close in zip(leaves, near.tolist(), strict=True) if close]
        for tip in leaves:
            inc = g.incident.get(tip)
            if inc is None or len(inc) != 1:
                continue
            eid = inc[0]
            base = g.other(eid, tip)
            if base == tip:
                continue
            path = g.oriented(eid, tip)
            dist = clearance_cells(unknown, path, border=False, cap_cells=cap)
            far = np.flatnonzero(dist >= margin_cells)
            changed = True
            changes += 1
            g.remove_edge(eid)
            if len(far):
                # Move the tip node back to the first pixel far enough from unknown.
                k = int(far[0])
                g.node_rc[tip] = (int(path[k, 0]), int(path[k, 1]))
                if k < len(path) - 1:
                    g.add_edge(tip, base, path[k:])
                elif g.degree(base) == 0:
                    g.remove_node(base)  # the tip moved onto the base node
                else:
                    g.remove_node(tip)
            elif g.degree(base) >= 1:
                g.remove_node(tip)
            else:
                # The component's only chain: keep its pixel farthest from the unknown.
                k = int(np.argmax(dist))
                g.remove_node(base)
                g.node_rc[tip] = (int(path[k, 0]), int(path[k, 1]))
        g.merge_degree_two()
        if not changed:
            break
    return changes


@njit(cache=True)
def _largest_hole_inside(ring, rep_rows, rep_cols, sizes):
    """Size of the largest hole whose pixel lies inside the closed pixel ring (-1 if none).

    Holes are sorted by row, so the ring's row span is one slice; the test is even-odd ray
    casting. A hole never meets the ring (the ring runs through free pixels), so one pixel
    of it decides.
    """
    r_lo = ring[:, 0].min()
    r_hi = ring[:, 0].max()
    c_lo = ring[:, 1].min()
    c_hi = ring[:, 1].max()
    i0 = np.searchsorted(rep_rows, r_lo)
    i1 = np.searchsorted(rep_rows, r_hi + 1)
    m = ring.shape[0]
    best = -1
    for h in range(i0, i1):
        y = rep_rows[h]
        x = rep_cols[h]
        if x < c_lo or x > c_hi:
            continue
        odd = False
        for k in range(m):
            ay = ring[k, 0]
            ax = ring[k, 1]
            by = ring[(k + 1) % m, 0]
            bx = ring[(k + 1) % m, 1]
            if (ay > y) != (by > y):
                xs = ax + (y - ay) * (bx - ax) / (by - ay)
                if x < xs:
                    odd = not odd
        if odd and sizes[h] > best:
            best = sizes[h]
    return best


def prune_small_loops(g: ChainGraph, blocked: NDArray[np.bool_], *, min_hole_cells: float) -> int:
    """Collapse loops of one or two chains around obstacles smaller than ``min_hole_cells``.

    Noise specks in SLAM maps are holes of the free space; thinning keeps each as a loop (two
    chains between the same junctions, or a self-loop), and each loop costs split nodes. A
    loop that encloses only holes smaller than the limit keeps its shorter chain (a self-loop
    on a junction goes). A pure ring (a self-loop on a node with nothing else) stays, so a
    component never loses its graph. Returns the number of chains removed.
    """
    if min_hole_cells <= 0:
        return 0
    removed = 0
    holes = None
    for _ in range(10):
        groups: dict[tuple[int, int], list[int]] = {}
        for eid, (a, b, _) in g.edges.items():
            groups.setdefault((min(a, b), max(a, b)), []).append(eid)
        loops = [
            (key, eids) for key, eids in groups.items()
            if (key[0] != key[1] and len(eids) >= 2)
            or (key[0] == key[1] and g.degree(key[0]) > 2)
        ]
        if not loops:
            break
        if holes is None:
            holes = _hole_table(blocked)
        rep_rows, rep_cols, sizes = holes
        cut = []
        for (a, b), eids in loops:
            order = sorted(eids, key=lambda e: path_length_cells(g.edges[e][2]))
            if a == b:
                candidates = [(e, g.edges[e][2]) for e in order]
            else:
                keep = order[0]
                candidates = [(e, np.concatenate([g.oriented(keep, a), g.oriented(e, b)[1:]]))
                              for e in order[1:]]
            for e, ring in candidates:
                largest = _largest_hole_inside(ring, rep_rows, rep_cols, sizes)
                if 0 <= largest < min_hole_cells:
                    cut.append((e, a, b))
        if not cut:
            break
        for e, _, _ in cut:
            if e in g.edges:
                g.remove_edge(e)
                removed += 1
        ends = {n for _, u, v in cut for n in (u, v)}
        g.merge_degree_two({n for n in ends if n in g.node_rc})
    return removed


def _hole_table(blocked: NDArray[np.bool_]) -> tuple[NDArray, NDArray, NDArray]:
    """Row, column (sorted by row) and size of one pixel of every hole of the free space.

    A hole is a 4-connected blocked region that does not touch the raster's border; its pixel
    is its first in raster order.
    """
    from toponav.topology.components import label  # noqa: PLC0415

    _, sizes, first = label(np.pad(blocked, 1, constant_values=True), eight=False)
    # Label 1 is the padding ring (raster order starts on it), the outside of every hole.
    step = blocked.shape[1] + 2
    rep_rows = first[2:] // step - 1
    rep_cols = first[2:] % step - 1
    order = np.argsort(rep_rows, kind="stable")
    return (
        np.ascontiguousarray(rep_rows[order]),
        np.ascontiguousarray(rep_cols[order]),
        sizes[2:][order].astype(np.int64),
    )

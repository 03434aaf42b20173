"""Chaining a skeleton into node-to-node pixel chains (Szabo, Algorithm 2, corrected).

Algorithm 2 (after Tombre et al. 2000) walks from every node through the skeleton, preferring
a non-node 4-neighbour, then a node 4-neighbour (end of chain), then a non-node 8-neighbour,
then a node 8-neighbour. That preference is the same as walking the *reduced* pixel graph in
which a diagonal link is dropped whenever the two pixels share a 4-neighbour on the skeleton
(this removes every triangle, so each pixel has a well-defined number of branches). Here:

- a pixel with 0 or 1 reduced neighbours is an **end** node, one with 3 or more is a junction
  pixel, and every 8-connected cluster of touching junction pixels is **one junction node**;
- the paper's first fix: a chain never starts from a pixel already consumed by another chain
  (each chain pixel is consumed once, so a chain is never walked twice);
- the paper's second fix: a chain ends at the first node pixel it meets and never runs on past
  it, so each neighbour of a node starts its own chain;
- a closed ring with no junction becomes a cycle: its first pixel (in raster order) becomes a
  node of kind ``ring`` with one self-loop chain;
- a chain with no interior pixel (an end pixel touching a junction, a one-pixel tip) is kept,
  and chains sharing both end nodes are all kept (the raw chains form a multigraph);
- every skeleton pixel belongs to exactly one node or is the interior of exactly one chain.

Reference: K. Tombre, C. Ah-Soon, P. Dosch, G. Masini, S. Tabbone, "Stable and robust
vectorization: how to make the right choices", GREC 1999, LNCS 1941 (2000), pp. 3-18.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from toponav.errors import InvalidParameterError

KIND_END = 0
KIND_JUNCTION = 1
KIND_RING = 2
KIND_NAMES = ("end", "junction", "ring")

_DR = np.array([-1, -1, 0, 1, 1, 1, 0, -1], np.int64)
_DC = np.array([0, -1, -1, -1, 0, 1, 1, 1], np.int64)


@njit(cache=True)
def _reduced(img, f, step, out):
    """Reduced neighbours of pixel ``f`` into ``out``; a diagonal counts only without a 4-path."""
    k = 0
    for i in range(8):
        dr = _DR[i]
        dc = _DC[i]
        g = f + dr * step + dc
        if not img[g]:
            continue
        if dr != 0 and dc != 0 and (img[f + dr * step] or img[f + dc]):
            continue
        out[k] = g
        k += 1
    return k


@njit(cache=True)
def _chain_kernel(img, step):
    """Nodes and chains of a zero-padded flat skeleton; see the module docstring."""
    n = img.size
    n_pix = 0
    for f in range(n):
        if img[f]:
            n_pix += 1
    pix = np.empty(n_pix, np.int64)
    j = 0
    for f in range(n):
        if img[f]:
            pix[j] = f
            j += 1
    nb = np.empty(8, np.int64)
    deg = np.zeros(n, np.int8)
    for i in range(n_pix):
        deg[pix[i]] = _reduced(img, pix[i], step, nb)
    node_of = np.full(n, -1, np.int32)
    parent = np.full(n, -1, np.int64)
    route_from = np.empty(n_pix + 1, np.int64)
    route_to = np.empty(n_pix + 1, np.int64)
    n_route = 0
    node_rep = np.empty(n_pix + 1, np.int64)
    node_kind = np.empty(n_pix + 1, np.int8)
    n_nodes = 0
    stack = np.empty(n_pix + 1, np.int64)
    for i in range(n_pix):
        f = pix[i]
        if node_of[f] >= 0 or deg[f] == 2:
            continue
        if deg[f] < 2:
            node_of[f] = n_nodes
            node_rep[n_nodes] = f
            node_kind[n_nodes] = 0
            n_nodes += 1
            continue
        # A cluster of touching junction pixels is one node; its representative is the
        # member closest to the cluster's centroid.
        node_of[f] = n_nodes
        top = 0
        stack[top] = f
        top += 1
        head = 0
        while head < top:
            g = stack[head]
            head += 1
            for k in range(8):
                h = g + _DR[k] * step + _DC[k]
                if img[h] and deg[h] >= 3 and node_of[h] < 0:
                    node_of[h] = n_nodes
                    stack[top] = h
                    top += 1
        sr = 0.0
        sc = 0.0
        for m in range(top):
            sr += stack[m] // step
            sc += stack[m] % step
        sr /= top
        sc /= top
        best = stack[0]
        best_d = 1e300
        for m in range(top):
            d = (stack[m] // step - sr) ** 2 + (stack[m] % step - sc) ** 2
            if d < best_d:
                best_d = d
                best = stack[m]
        node_rep[n_nodes] = best
        node_kind[n_nodes] = 1
        # BFS tree of the cluster rooted at the representative: the pixel route from any
        # member to the node's own pixel (a cluster may wrap around a one-pixel hole).
        top = 0
        stack[top] = best
        top += 1
        head = 0
        parent[best] = best
        while head < top:
            g = stack[head]
            head += 1
            for k in range(8):
                h = g + _DR[k] * step + _DC[k]
                if node_of[h] == n_nodes and parent[h] < 0:
                    parent[h] = g
                    route_from[n_route] = h
                    route_to[n_route] = g
                    n_route += 1
                    stack[top] = h
                    top += 1
        n_nodes += 1
    consumed = np.zeros(n, np.bool_)
    chain_pix = np.empty(2 * n_pix + 2, np.int64)
    chain_off = np.zeros(2 * n_pix + 2, np.int64)
    chain_src = np.empty(2 * n_pix + 2, np.int32)
    chain_dst = np.empty(2 * n_pix + 2, np.int32)
    n_chains = 0
    used = 0
    nb2 = np.empty(8, np.int64)
    for i in range(n_pix):
        p = pix[i]
        a = node_of[p]
        if a < 0:
            continue
        k = _reduced(img, p, step, nb)
        for t in range(k):
            q = nb[t]
            b = node_of[q]
            if b >= 0:
                # Two node pixels touching: an edge with no interior pixel, listed once.
                if b != a and p < q:
                    chain_pix[used] = p
                    chain_pix[used + 1] = q
                    used += 2
                    chain_src[n_chains] = a
                    chain_dst[n_chains] = b
                    n_chains += 1
                    chain_off[n_chains] = used
                continue
            if consumed[q]:
                continue  # fix 1: never start a chain from a consumed pixel
            chain_pix[used] = p
            used += 1
            prev = p
            cur = q
            while True:
                chain_pix[used] = cur
                used += 1
                if node_of[cur] >= 0:
                    break  # fix 2: a chain stops at the first node it reaches
                consumed[cur] = True
                m = _reduced(img, cur, step, nb2)
                nxt = nb2[0] if nb2[0] != prev else nb2[1]
                if m < 2:
                    break
                prev = cur
                cur = nxt
            chain_src[n_chains] = a
            chain_dst[n_chains] = node_of[chain_pix[used - 1]]
            n_chains += 1
            chain_off[n_chains] = used
    # Rings without any node: the first pixel becomes a node with a self-loop chain.
    for i in range(n_pix):
        s = pix[i]
        if node_of[s] >= 0 or consumed[s]:
            continue
        node_of[s] = n_nodes
        node_rep[n_nodes] = s
        node_kind[n_nodes] = 2
        _reduced(img, s, step, nb)
        chain_pix[used] = s
        used += 1
        prev = s
        cur = nb[0]
        while True:
            chain_pix[used] = cur
            used += 1
            if cur == s:
                break
            consumed[cur] = True
            _reduced(img, cur, step, nb2)
            nxt = nb2[0] if nb2[0] != prev else nb2[1]
            prev = cur
            cur = nxt
        chain_src[n_chains] = n_nodes
        chain_dst[n_chains] = n_nodes
        n_chains += 1
        chain_off[n_chains] = used
        n_nodes += 1
    # Each chain continued through the junction clusters at its ends to the node pixels
    # (the route of a cluster pixel follows ``parent`` to the representative).
    n_routed = 0
    for c in range(n_chains):
        for end in (chain_pix[chain_off[c]], chain_pix[chain_off[c + 1] - 1]):
            g = end
            while parent[g] >= 0 and parent[g] != g:
                g = parent[g]
                n_routed += 1
    routed_pix = np.empty(used + n_routed, np.int64)
    routed_off = np.zeros(n_chains + 1, np.int64)
    k = 0
    for c in range(n_chains):
        s = chain_off[c]
        e = chain_off[c + 1] - 1
        # The route from the first pixel, reversed: representative first.
        m = 1
        g = chain_pix[s]
        while parent[g] >= 0 and parent[g] != g:
            g = parent[g]
            m += 1
        g = chain_pix[s]
        for j in range(m - 1, -1, -1):
            routed_pix[k + j] = g
            g = parent[g]
        k += m
        for j in range(s + 1, e):
            routed_pix[k] = chain_pix[j]
            k += 1
        g = chain_pix[e]
        routed_pix[k] = g
        k += 1
        while parent[g] >= 0 and parent[g] != g:
            g = parent[g]
            routed_pix[k] = g
            k += 1
        routed_off[c + 1] = k
    return (
        node_of,
        routed_pix[:k].copy(),
        routed_off,
        route_from[:n_route].copy(),
        route_to[:n_route].copy(),
        node_rep[:n_nodes].copy(),
        node_kind[:n_nodes].copy(),
        chain_pix[:used].copy(),
        chain_off[: n_chains + 1].copy(),
        chain_src[:n_chains].copy(),
        chain_dst[:n_chains].copy(),
    )


@dataclass(frozen=True)
class Chains:
    """The raw chains of a skeleton (the paper's Fig. 9 graph, as a multigraph).

    Attributes
    ----------
    node_rc : ndarray of int, shape (N, 2)
        ``[row, col]`` of each node's representative pixel.
    node_kind : ndarray of int8, shape (N,)
        ``KIND_END``, ``KIND_JUNCTION`` or ``KIND_RING`` (names in ``KIND_NAMES``).
    node_label : ndarray of int32, shape (rows, cols)
        Node id of every node pixel (all pixels of a junction cluster), ``-1`` elsewhere.
    node_route : dict
        For each junction-cluster pixel ``(row, col)`` other than a representative, the next
        pixel on its route inside the cluster to the node's representative.
    src, dst : ndarray of int, shape (M,)
        End nodes of each chain (equal for a self-loop).
    paths : tuple of ndarray, each shape (K, 2)
        ``[row, col]`` pixels of each chain from a pixel of ``src`` to a pixel of ``dst``;
        the interior pixels are the chain's own.
    anchored_paths : tuple of ndarray, optional
        Each path continued through the junction clusters at its ends to the node pixels
        (``node_rc``), as :meth:`route_to_node` routes them; ``None``: not computed.
    """

    node_rc: NDArray[np.int64]
    node_kind: NDArray[np.int8]
    node_label: NDArray[np.int32]
    node_route: dict
    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    paths: tuple[NDArray[np.int64], ...]
    anchored_paths: tuple[NDArray[np.int64], ...] | None = None

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.node_kind)

    @property
    def n_chains(self) -> int:
        """Number of chains."""
        return len(self.paths)

    def route_to_node(self, row: int, col: int) -> NDArray[np.int64]:
        """Pixels ``[row, col]`` from a node pixel to its node's representative (inclusive)."""
        out = [(row, col)]
        nxt = self.node_route.get(out[-1])
        while nxt is not None:
            out.append(nxt)
            nxt = self.node_route.get(nxt)
        return np.array(out, np.int64)


def _unpadded_cells(flat: NDArray[np.integer], step: int) -> NDArray[np.int64]:
    """``[row, col]`` in the unpadded raster of flat indices into the 1-padded one."""
    out = np.empty((flat.shape[0], 2), np.int64)
    np.floor_divide(flat, step, out=out[:, 0])
    np.remainder(flat, step, out=out[:, 1])
    out -= 1
    return out


def chain_skeleton(skeleton: ArrayLike) -> Chains:
    """Split a skeleton into nodes and node-to-node pixel chains (Algorithm 2, corrected).

    Parameters
    ----------
    skeleton : array_like of bool, shape (rows, cols)
        A thin skeleton (e.g. from :func:`toponav.topology.thinning.thin`). Thicker input is
        accepted; its thick parts become junction clusters.

    Returns
    -------
    Chains

    Examples
    --------
    >>> import numpy as np
    >>> sk = np.zeros((3, 7), bool); sk[1, 1:6] = True
    >>> c = chain_skeleton(sk)
    >>> c.n_nodes, c.n_chains, len(c.paths[0])
    (2, 1, 5)
    """
    arr = np.asarray(skeleton)
    if arr.ndim != 2 or arr.dtype != np.bool_:
        raise InvalidParameterError(
            f"skeleton must be a 2-D boolean array, got shape {arr.shape} dtype {arr.dtype}"
        )
    rows, cols = arr.shape
    padded = np.zeros((rows + 2, cols + 2), np.uint8)
    padded[1:-1, 1:-1] = arr
    step = cols + 2
    node_of, apix, aoff, r_from, r_to, rep, kind, cpix, coff, csrc, cdst = _chain_kernel(
        padded.reshape(-1), step
    )
    node_rc = _unpadded_cells(rep, step)
    rc = _unpadded_cells(cpix, step)
    bounds = coff.tolist()
    paths = tuple(rc[bounds[i] : bounds[i + 1]] for i in range(len(csrc)))
    arc = _unpadded_cells(apix, step)
    bounds = aoff.tolist()
    anchored = tuple(arc[bounds[i] : bounds[i + 1]] for i in range(len(csrc)))
    label = node_of.reshape(rows + 2, cols + 2)[1:-1, 1:-1].copy()
    a = _unpadded_cells(r_from, step).T.tolist()
    b = _unpadded_cells(r_to, step).T.tolist()
    route = dict(zip(zip(a[0], a[1], strict=True), zip(b[0], b[1], strict=True), strict=True))
    return Chains(
        node_rc=node_rc.reshape(-1, 2),
        node_kind=kind,
        node_label=label,
        node_route=route,
        src=csrc.astype(np.int64),
        dst=cdst.astype(np.int64),
        paths=paths,
        anchored_paths=anchored,
    )

"""``build_graph``: occupancy free space -> navigation graph (Szabo, sections 3.1-3.3).

Pipeline: (configuration space) -> drop components too small for the robot -> thinning
(Algorithm 1, :mod:`.thinning`) -> chaining (Algorithm 2, :mod:`.chaining`) -> pruning of spurs
and of tips near unknown cells (:mod:`.pruning`) -> splitting (Algorithm 3, :mod:`.splitting`),
every segment checked in free space -> a frozen :class:`TopoGraph`.

Units: every ``*_m`` parameter is in metres and converted with the frame's resolution; a
``None`` default scales with the map (it is stated in cells below) so the same defaults suit
the paper's arenas (about 1 cm cells) and building maps (5-10 cm cells).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import networkx as nx
import numpy as np
from numpy.typing import ArrayLike, NDArray

from toponav.errors import InvalidParameterError
from toponav.frame import GridFrame
from toponav.topology.chaining import Chains, chain_skeleton
from toponav.topology.components import label, select_kernel
from toponav.topology.pruning import (
    ChainGraph,
    path_lengths_cells,
    prune_small_loops,
    prune_spurs,
    prune_unknown,
)
from toponav.topology.splitting import METHODS, max_deviation_index, split_paths
from toponav.topology.thinning import thin

NODE_KINDS = ("junction", "end", "split")


@dataclass(frozen=True)
class TopoGraph:
    """A navigation graph with the intermediate results that made it.

    Attributes
    ----------
    graph : networkx.Graph
        Frozen simple graph (no self-loops, no parallel edges: a ring without junction becomes
        a cycle of at least three ``split`` nodes, and a second chain between two nodes is kept
        by splitting it at its farthest pixel; the raw multigraph is in ``chains``; two
        chains without an interior pixel between the same nodes collapse into one edge).
        Node attributes: ``x``, ``y``
        (world metres, cell centre), ``row``, ``col``, ``kind`` (``junction`` | ``end`` |
        ``split``). Edge attributes: ``path`` (K, 2) int array of ``[row, col]`` chain pixels
        from the ``row, col`` of the smaller node id to the other, ``length_m`` (straight
        segment between the two nodes: what the robot drives) and ``chain_length_m``.
    frame : GridFrame
        Geometry of the grid.
    skeleton : ndarray of bool
        Output of thinning (read-only), the paper's Fig. 5.
    chains : Chains
        Raw chains before pruning and splitting, the paper's Fig. 9.
    free : ndarray of bool
        The free mask the graph was built on (after clearance and small-component removal).
    timings_s : mapping
        Wall seconds per stage (``prepare``, ``thin``, ``chain``, ``prune``, ``split``,
        ``build``, ``total``).
    params : mapping
        The effective parameters (metres).
    """

    graph: nx.Graph
    frame: GridFrame
    skeleton: NDArray[np.bool_]
    chains: Chains
    free: NDArray[np.bool_]
    timings_s: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    params: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))

    @property
    def n_nodes(self) -> int:
        """Number of graph nodes."""
        return self.graph.number_of_nodes()

    @property
    def n_edges(self) -> int:
        """Number of graph edges."""
        return self.graph.number_of_edges()

    def node_xy(self) -> NDArray[np.float64]:
        """World positions of the nodes in ``graph.nodes`` order, shape (N, 2)."""
        g = self.graph
        return np.array([(g.nodes[n]["x"], g.nodes[n]["y"]) for n in g], float).reshape(-1, 2)


def _metres(name: str, value: float | None, default_m: float) -> float:
    if value is None:
        return default_m
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise InvalidParameterError(f"{name} must be a finite number >= 0 metres, got {value!r}")
    return float(value)


def _mask(name: str, value: ArrayLike, shape: tuple[int, int]) -> NDArray[np.bool_]:
    arr = np.asarray(value)
    if arr.dtype != np.bool_ or arr.shape != shape:
        raise InvalidParameterError(
            f"{name} must be a boolean array of the frame's shape {shape}, "
            f"got dtype {arr.dtype} shape {arr.shape}"
        )
    return arr


def _drop_small(free: NDArray[np.bool_], min_cells: int) -> NDArray[np.bool_]:
    """Free cells of the 8-connected components with at least ``min_cells`` cells."""
    if min_cells <= 1 or not free.any():
        return free
    labels, sizes, _ = label(free, eight=True)
    keep = sizes >= min_cells
    if keep[1:].all():
        return free
    keep[0] = False
    return select_kernel(labels, keep)


def build_graph(
    free: ArrayLike,
    frame: GridFrame,
    *,
    unknown: ArrayLike | None = None,
    split_limit_m: float | None = None,
    prune_length_m: float | None = None,
    method: str = "rosin-west",
    clearance_m: float = 0.0,
    spur_clearance_ratio: float = 2.0,
    unknown_margin_m: float | None = None,
    min_component_m2: float | None = None,
    min_hole_m2: float | None = None,
) -> TopoGraph:
    """Navigation graph of the free space of a grid (thinning, chaining, pruning, splitting).

    Parameters
    ----------
    free : array_like of bool, shape ``frame.shape``
        Cells the robot may occupy (for an explorer: the configuration space of the known free
        cells). Unknown cells are never free.
    frame : GridFrame
        Grid geometry (resolution, origin).
    unknown : array_like of bool, optional
        Unexplored cells; leaf chains are cut back ``unknown_margin_m`` from them.
    split_limit_m : float, optional
        The paper's LIMIT: maximum distance of a chain from its straight edge. Default
        ``max(2 cells, 0.05 m)``.
    prune_length_m : float, optional
        Spurs no longer than this are removed. Default 3 cells.
    method : {"rosin-west", "wall-danielsson"}
        Splitting algorithm (Algorithm 3, or the faster area criterion).
    clearance_m : float
        Shrink the free space by a disc of this radius first (the robot's body); 0 keeps it.
    spur_clearance_ratio : float
        Spurs no longer than this many times (half-width at the junction - half-width at the
        tip) are removed: 2.0 removes branches into corners of 60 degrees or more.
    unknown_margin_m : float, optional
        Distance kept between leaf tips and unknown cells. Default 2 cells.
    min_component_m2 : float, optional
        Free components smaller than this are dropped. Default 9 cells.
    min_hole_m2 : float, optional
        A loop of the graph around obstacles all smaller than this keeps one chain (noise
        specks of SLAM maps); the obstacles stay blocked. Default 4 cells; 0 keeps every loop.

    Returns
    -------
    TopoGraph
        Each kept 8-connected free component becomes exactly one connected graph component.

    Examples
    --------
    >>> import numpy as np
    >>> from toponav.frame import GridFrame
    >>> free = np.zeros((7, 30), bool); free[2:5, 1:29] = True
    >>> topo = build_graph(free, GridFrame(free.shape, 0.1))
    >>> topo.n_nodes, topo.n_edges
    (2, 1)
    """
    t0 = time.perf_counter()
    free_arr = _mask("free", free, frame.shape)
    unknown_arr = None if unknown is None else _mask("unknown", unknown, frame.shape)
    if method not in METHODS:
        raise InvalidParameterError(f"method must be one of {METHODS}, got {method!r}")
    res = frame.resolution_m
    limit_m = _metres("split_limit_m", split_limit_m, max(2 * res, 0.05))
    if limit_m <= 0:
        raise InvalidParameterError(f"split_limit_m must be > 0 metres, got {split_limit_m!r}")
    prune_m = _metres("prune_length_m", prune_length_m, 3 * res)
    clear_m = _metres("clearance_m", clearance_m, 0.0)
    ratio = _metres("spur_clearance_ratio", spur_clearance_ratio, 2.0)
    margin_m = _metres("unknown_margin_m", unknown_margin_m, 2 * res)
    min_m2 = _metres("min_component_m2", min_component_m2, 9 * res * res)
    hole_m2 = _metres("min_hole_m2", min_hole_m2, 4 * res * res)

    work = free_arr if unknown_arr is None else free_arr & ~unknown_arr
    if clear_m > 0:
        from toponav.world.reachability import configuration_free  # noqa: PLC0415

        work = work & configuration_free(~work, clear_m / res)
    work = _drop_small(work, math.ceil(min_m2 / (res * res) - 1e-9))
    blocked = ~work
    t1 = time.perf_counter()
    skeleton = thin(work)
    t2 = time.perf_counter()
    chains = chain_skeleton(skeleton)
    t3 = time.perf_counter()
    cg = ChainGraph.from_chains(chains)
    prune_small_loops(cg, blocked, min_hole_cells=hole_m2 / (res * res) - 1e-9)
    prune_spurs(cg, blocked, prune_length_cells=prune_m / res, spur_clearance_ratio=ratio)
    if unknown_arr is not None:
        prune_unknown(cg, unknown_arr, margin_cells=margin_m / res)
    t4 = time.perf_counter()
    eids = sorted(cg.edges)
    vertices = split_paths(
        [cg.edges[e][2] for e in eids], blocked, limit_cells=limit_m / res, method=method
    )
    t5 = time.perf_counter()
    graph = _assemble(cg, eids, vertices, frame, blocked, limit_m / res, method)
    t6 = time.perf_counter()
    skeleton.setflags(write=False)
    work = work.copy() if work is free_arr else work
    work.setflags(write=False)
    timings = {
        "prepare": t1 - t0,
        "thin": t2 - t1,
        "chain": t3 - t2,
        "prune": t4 - t3,
        "split": t5 - t4,
        "build": t6 - t5,
        "total": t6 - t0,
    }
    params: dict[str, Any] = {
        "split_limit_m": limit_m,
        "prune_length_m": prune_m,
        "method": method,
        "clearance_m": clear_m,
        "spur_clearance_ratio": ratio,
        "unknown_margin_m": margin_m,
        "min_component_m2": min_m2,
        "min_hole_m2": hole_m2,
    }
    return TopoGraph(
        graph=nx.freeze(graph),
        frame=frame,
        skeleton=skeleton,
        chains=chains,
        free=work,
        timings_s=MappingProxyType(timings),
        params=MappingProxyType(params),
    )


def _assemble(  # noqa: PLR0917
    cg: ChainGraph,
    eids: list[int],
    vertices: list[NDArray[np.int64]],
    frame: GridFrame,
    blocked: NDArray[np.bool_],
    limit_cells: float,
    method: str,
) -> nx.Graph:
    """The simple networkx graph from pruned chains and their split vertices.

    Nodes and edges are collected first and added to the graph in one call each, in the
    order they were made (the graph's node and adjacency order), with the node positions of
    all nodes from one array expression and the chain lengths of all edges from one kernel
    call. Every path starts at its first node's pixel and ends at its second's (the chains
    are anchored at their nodes and cut at split nodes), so an edge's straight length comes
    from its nodes' cells.
    """
    res = frame.resolution_m
    node_r: list[int] = []
    node_c: list[int] = []
    kinds: list[str] = []
    pieces: list[tuple[int, int, NDArray[np.int64]]] = []
    linked: set[tuple[int, int]] = set()
    ids: dict[int, int] = {}
    incident = cg.incident
    for n in sorted(cg.node_rc):
        deg = len(incident[n])
        ids[n] = len(ids)
        r, c = cg.node_rc[n]
        node_r.append(int(r))
        node_c.append(int(c))
        kinds.append("end" if deg <= 1 else ("junction" if deg >= 3 else "split"))

    def new_splits(rcs: list[list[int]]) -> list[int]:
        first = len(kinds)
        for r, c in rcs:
            node_r.append(r)
            node_c.append(c)
            kinds.append("split")
        return list(range(first, len(kinds)))

    def add_piece(u: int, v: int, piece: NDArray[np.int64]) -> None:
        pair = (u, v) if u < v else (v, u)
        if u != v and pair not in linked:
            linked.add(pair)
            pieces.append((u, v, piece))
            return
        # A self-loop or a second chain between the same nodes: keep it by splitting it at
        # its farthest pixel (a new ``split`` node), each half verified again.
        k = max_deviation_index(piece)
        if k < 0:
            return  # no pixel to split at: the existing straight edge already covers it
        w = new_splits([piece[k].tolist()])[0]
        for a, b, part in ((u, w, piece[: k + 1]), (w, v, piece[k:])):
            cuts = split_paths([part], blocked, limit_cells=limit_cells, method=method)[0]
            add_polyline(a, b, part, cuts)

    def add_polyline(a: int, b: int, path: NDArray[np.int64], cuts: NDArray[np.int64]) -> None:
        bounds = cuts.tolist()
        if len(bounds) == 2:  # most chains: one straight edge, no split node
            add_piece(a, b, path[bounds[0] : bounds[1] + 1])
            return
        chain_nodes = [a, *new_splits(path[cuts[1:-1]].tolist()), b]
        for j in range(len(bounds) - 1):
            add_piece(chain_nodes[j], chain_nodes[j + 1], path[bounds[j] : bounds[j + 1] + 1])

    for e, cuts in zip(eids, vertices, strict=True):
        a, b, path = cg.edges[e]
        add_polyline(ids[a], ids[b], path, cuts)
    # Each edge's path runs from the smaller node id to the other.
    paths = [
        np.ascontiguousarray(piece if u < v else piece[::-1], dtype=np.int64)
        for u, v, piece in pieces
    ]
    chain_cells = path_lengths_cells(paths)
    # Same as frame.cell_to_world of each node (the same float operations, elementwise).
    ox, oy = frame.origin_xy_m
    xs = (ox + (np.array(node_c, dtype=np.int64) + 0.5) * res).tolist()
    ys = (oy + (frame.rows - np.array(node_r, dtype=np.int64) - 0.5) * res).tolist()
    g = nx.Graph()
    # Plain ids, then each node's attributes into its (empty) data dict: the same graph as
    # add_nodes_from((n, attrs)), whose per-node ``n in graph`` test of the tuple raises and
    # catches a TypeError.
    g.add_nodes_from(range(len(kinds)))
    # The node data view yields each node's own attribute dict, in node order.
    for (_, data), x, y, r, c, kind in zip(
        g.nodes(data=True), xs, ys, node_r, node_c, kinds, strict=True
    ):
        data.update({"x": x, "y": y, "row": r, "col": c, "kind": kind})
    edges = []
    for (u, v, _), path, chain in zip(pieces, paths, chain_cells, strict=True):
        path.setflags(write=False)
        lo, hi = (u, v) if u < v else (v, u)
        dr = node_r[hi] - node_r[lo]
        dc = node_c[hi] - node_c[lo]
        attrs = {"path": path, "length_m": math.hypot(dr, dc) * res, "chain_length_m": chain * res}
        edges.append((u, v, attrs))
    g.add_edges_from(edges)
    return g

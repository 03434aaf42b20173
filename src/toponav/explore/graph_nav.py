"""Graph navigation for the topological explorer: goal nodes, joining points, A* (Szabo 3.4).

The paper's navigation step, as plain functions on arrays and networkx graphs:

1. **Goal nodes** (:func:`goal_node_scores`): nodes of the graph "where unexplored region is
   close" - nodes with enough *frontier* cells (unknown cells 8-adjacent to known free space)
   within a disc of the sensing radius (sonar range + body radius) around them. Counting only
   frontier cells, not every unknown cell, keeps the unknown inside thick walls (which no
   sonar ever sees) from making a node a goal for ever.
2. **Joining a point to the graph** (:func:`join_candidates`): the robot's position (and a
   fallback goal) is linked to the nearest nodes it reaches along a straight line that stays
   in configuration space, checked by exact traversal (:func:`toponav.raycast.segment_is_clear`).
3. **A*** (:func:`plan_path`): one ``networkx.astar_path`` call from the robot to a virtual
   *super goal* linked to every goal by an edge whose weight is a small penalty that falls with
   the goal's unexplored count. The heuristic (Euclidean distance to the nearest goal) is
   admissible for that graph, so the single search returns the goal with the shortest path
   length, ties going to the goal with more unexplored space around it (Hart, Nilsson and
   Raphael 1968; networkx ``astar_path``).
4. **Fallback goals** (:func:`fallback_targets`): frontier pieces no node is near (a corner of a
   big room far from the skeleton) get a target cell of configuration space near them, joined
   to the graph like the robot, so an almost explored arena does not end too early.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from skimage.graph import MCP_Geometric

from toponav.explore import topo_kernels as tk
from toponav.frame import GridFrame
from toponav.raycast import segment_is_clear

ROBOT = "__robot__"
SUPER_GOAL = "__goal__"
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class PlannedPath:
    """A path from the robot to one goal.

    Attributes
    ----------
    waypoints_xy_m : tuple of (float, float)
        World positions to drive to in order, excluding the robot's own position; the last
        one is the goal.
    nodes : tuple
        Graph node ids along the path (fallback targets appear as ``("target", k)``).
    goal : object
        The goal's id: a node id, or ``("target", k)``.
    goal_xy_m : tuple of float
        The goal's world position.
    length_m : float
        Path length (edge ``length_m`` plus the straight joining segments).
    """

    waypoints_xy_m: tuple[tuple[float, float], ...]
    nodes: tuple
    goal: object
    goal_xy_m: tuple[float, float]
    length_m: float


def as_simple_graph(graph: nx.Graph) -> nx.Graph:
    """A plain ``nx.Graph`` copy with one ``length_m`` per node pair and no self-loops.

    Parallel chains between two nodes (a multigraph) collapse to the shortest; the robot drives
    the straight segment between the nodes either way. Node attributes are kept.
    """
    if hasattr(graph, "graph") and not isinstance(graph, nx.Graph):  # a TopoGraph wrapper
        graph = graph.graph
    simple = nx.Graph()
    simple.add_nodes_from(graph.nodes(data=True))
    for u, v, stored in graph.edges(data="length_m"):
        if u == v:
            continue
        length = stored
        if length is None:
            a, b = graph.nodes[u], graph.nodes[v]
            length = math.hypot(a["x"] - b["x"], a["y"] - b["y"])
        old = simple.get_edge_data(u, v)
        if old is None or length < old["length_m"]:
            simple.add_edge(u, v, length_m=float(length))
    return simple


def node_arrays(graph: nx.Graph) -> tuple[list, NDArray[np.float64]]:
    """Node ids in graph order and their world positions, shape ``(N, 2)``."""
    ids = list(graph.nodes)
    xy = np.array([(graph.nodes[n]["x"], graph.nodes[n]["y"]) for n in ids], dtype=float)
    return ids, xy.reshape(-1, 2)


def dilate8(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``mask`` grown by one cell in the 8 directions (by slicing; 10x faster than scipy's)."""
    rows_or = mask.copy()
    rows_or[1:] |= mask[:-1]
    rows_or[:-1] |= mask[1:]
    out = rows_or.copy()
    out[:, 1:] |= rows_or[:, :-1]
    out[:, :-1] |= rows_or[:, 1:]
    return out


def frontier_mask(
    free: NDArray[np.bool_],
    unknown: NDArray[np.bool_],
    ignored: NDArray[np.bool_] | None = None,
    *,
    min_piece_cells: int = 1,
) -> NDArray[np.bool_]:
    """Unknown cells 8-adjacent to known free cells, minus ``ignored`` ones (given up on).

    With ``min_piece_cells > 1``, 8-connected pieces of fewer cells are dropped: the specks a
    sonar leaves unresolved on a wall surface are worth no trip, while the edge of unexplored
    space is a long line of cells.
    """
    if ignored is None:
        ignored = np.zeros(free.shape, dtype=np.bool_)
    # One numba pass (mark, then flood each 8-connected piece to drop the small ones).
    return tk.frontier_mask_kernel(
        np.ascontiguousarray(free, dtype=np.bool_),
        np.ascontiguousarray(unknown, dtype=np.bool_),
        np.ascontiguousarray(ignored, dtype=np.bool_),
        int(min_piece_cells),
    )


def disc_offsets(radius_cells: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Row and column offsets of the cells whose centres lie within ``radius_cells``."""
    k = math.floor(radius_cells)
    dr, dc = np.mgrid[-k : k + 1, -k : k + 1]
    inside = dr * dr + dc * dc <= radius_cells * radius_cells
    return dr[inside], dc[inside]


def count_in_discs(
    mask: NDArray[np.bool_], frame: GridFrame, xy_m: NDArray[np.float64], radius_m: float
) -> NDArray[np.int64]:
    """Number of ``mask`` cells within ``radius_m`` of each world point, shape ``(N,)``.

    One numba pass (:func:`toponav.explore.topo_kernels.count_in_discs_kernel`): a
    summed-area table gives the count of the bounding square in O(1); only points whose
    square holds any cell pay for the exact disc.
    """
    if len(xy_m) == 0:
        return np.zeros(0, dtype=np.int64)
    dr, dc = disc_offsets(radius_m / frame.resolution_m)
    r0, c0 = frame.world_to_cell(xy_m[:, 0], xy_m[:, 1])
    return tk.count_in_discs_kernel(
        np.ascontiguousarray(mask, dtype=np.bool_),
        np.asarray(r0, dtype=np.int64),
        np.asarray(c0, dtype=np.int64),
        math.floor(radius_m / frame.resolution_m),
        dr,
        dc,
    )


def goal_node_scores(
    graph: nx.Graph,
    frontier: NDArray[np.bool_],
    frame: GridFrame,
    *,
    radius_m: float,
    min_cells: int,
) -> dict:
    """Goal nodes and their frontier counts: nodes with ``>= min_cells`` frontier cells nearby.

    Parameters
    ----------
    graph : networkx.Graph
        Nodes with ``x``, ``y`` attributes (metres).
    frontier : ndarray of bool
        :func:`frontier_mask` of the current grid.
    frame : GridFrame
        The grid's frame.
    radius_m : float
        Disc radius around a node (the sensing radius: sonar range + body radius).
    min_cells : int
        Fewest frontier cells that make a node worth visiting.

    Returns
    -------
    dict
        ``{node: frontier cell count}`` for the goal nodes only.
    """
    ids, xy = node_arrays(graph)
    counts = count_in_discs(frontier, frame, xy, radius_m)
    return {n: int(k) for n, k in zip(ids, counts.tolist(), strict=True) if k >= min_cells}


def join_candidates(
    xy_m: tuple[float, float],
    node_ids: list,
    node_xy_m: NDArray[np.float64],
    blocked: NDArray[np.bool_],
    frame: GridFrame,
    *,
    max_candidates: int,
    max_distance_m: float = math.inf,
) -> list[tuple[object, float]]:
    """Nodes a point reaches along a straight line through unblocked cells, nearest first.

    The ``max_candidates`` nearest nodes (Euclidean) are tried in order; each straight segment
    is checked by exact grid traversal on ``blocked`` (Amanatides-Woo, via
    :func:`toponav.raycast.segment_is_clear`). Linking to several nodes, not just the nearest,
    lets A* leave towards the goal instead of first driving back to a node behind the robot.

    Returns
    -------
    list of (node, distance_m)
        The clear links, nearest first (empty when none is clear).
    """
    if len(node_ids) == 0:
        return []
    d = np.hypot(node_xy_m[:, 0] - xy_m[0], node_xy_m[:, 1] - xy_m[1])
    order = np.argsort(d, kind="stable")[:max_candidates]
    u0, v0 = (float(a) for a in frame.world_to_image(xy_m[0], xy_m[1]))
    links = []
    for i in order.tolist():
        if d[i] > max_distance_m:
            break
        u1, v1 = (float(a) for a in frame.world_to_image(node_xy_m[i, 0], node_xy_m[i, 1]))
        if segment_is_clear(blocked, u0, v0, u1, v1):
            links.append((node_ids[i], float(d[i])))
    return links


def join_by_grid_path(
    xy_m: tuple[float, float],
    node_ids: list,
    node_xy_m: NDArray[np.float64],
    config_free: NDArray[np.bool_],
    frame: GridFrame,
    *,
    mcp: MCP_Geometric | None = None,
) -> tuple[object, float, tuple[tuple[float, float], ...]] | None:
    """Join a point to the graph through configuration space when no straight line is clear.

    The graph is pruned back from unexplored space (Szabo 3.3), so a frontier just through a
    door often has no node in straight sight. A minimum-cost grid path (8-connected,
    ``skimage.graph.MCP_Geometric``) through configuration space reaches the nearest node;
    it is shortened to straight segments that stay in configuration space ("string
    pulling", each segment checked by exact traversal).

    ``mcp``: :func:`grid_path_finder` of ``config_free``, to share one between several
    joins on the same configuration space.

    Returns
    -------
    (node, length_m, via) or None
        The node, the length of the pulled path, and the corner points between the node and
        the point, ordered from the node towards the point.
    """
    rows, cols = frame.shape
    r0, c0 = (int(a) for a in frame.world_to_cell(*xy_m))
    if not (0 <= r0 < rows and 0 <= c0 < cols and config_free[r0, c0]) or len(node_ids) == 0:
        return None
    nr, nc = frame.world_to_cell(node_xy_m[:, 0], node_xy_m[:, 1])
    ok = (nr >= 0) & (nr < rows) & (nc >= 0) & (nc < cols)
    ok[ok] = config_free[nr[ok], nc[ok]]
    if not ok.any():
        return None
    if mcp is None:
        mcp = grid_path_finder(config_free)
    ends = [(int(r), int(c)) for r, c in zip(nr[ok], nc[ok], strict=True)]
    # Dijkstra stops at the first node it settles: the cheapest (the old full search to every
    # node cost a flood of the whole component, ~3 ms; ties between equally far nodes may
    # now go to another one of them).
    cumulative, _ = mcp.find_costs([(r0, c0)], ends, find_all_ends=False)
    costs = np.array([cumulative[e] for e in ends])
    best = int(np.argmin(costs))
    if not np.isfinite(costs[best]):
        return None
    cells = mcp.traceback(ends[best])  # from the point to the node
    blocked = ~config_free
    corners = [cells[0]]
    i = 0
    while i < len(cells) - 1:
        j = len(cells) - 1
        a = corners[-1]
        while j > i + 1 and not segment_is_clear(
            blocked, a[1] + 0.5, a[0] + 0.5, cells[j][1] + 0.5, cells[j][0] + 0.5
        ):
            j -= 1
        corners.append(cells[j])
        i = j
    pts = [tuple(float(v) for v in frame.cell_to_world(r, c)) for r, c in corners]
    pts[0] = (float(xy_m[0]), float(xy_m[1]))
    node = node_ids[int(np.flatnonzero(ok)[best])]
    pts[-1] = (float(node_xy_m[node_ids.index(node), 0]), float(node_xy_m[node_ids.index(node), 1]))
    length = sum(math.dist(pts[k], pts[k + 1]) for k in range(len(pts) - 1))
    via = tuple(reversed(pts[1:-1]))
    return node, float(length), via


def grid_path_finder(config_free: NDArray[np.bool_]) -> MCP_Geometric:
    """The minimum-cost path finder of :func:`join_by_grid_path` (unit cost in C-space)."""
    return MCP_Geometric(np.where(config_free, 1.0, -1.0))


def fallback_targets(
    frontier: NDArray[np.bool_],
    config_free: NDArray[np.bool_],
    covered: NDArray[np.bool_],
    frame: GridFrame,
    *,
    free: NDArray[np.bool_],
    sense_radius_m: float,
    min_cells: int,
    tries_per_piece: int = 8,
) -> list[tuple[tuple[float, float], int]]:
    """Targets for frontier pieces that no goal node covers.

    Each 8-connected piece of frontier cells outside ``covered`` (the discs of the goal nodes)
    with at least ``min_cells`` cells gets one target: the configuration-free cell nearest to
    one of its cells, for the piece cell closest to configuration space that is within
    ``sense_radius_m`` of it *and in sight* of it (the straight line runs through known free
    cells, so a sonar there can see it; a frontier on the far side of a wall is no target).
    Up to ``tries_per_piece`` cells per piece are tried, nearest first.

    Returns
    -------
    list of ((x_m, y_m), cells)
        Target world positions and the size of the frontier piece, largest piece first.
    """
    rest = frontier & ~covered
    if not rest.any() or not config_free.any():
        return []
    labels, count = ndimage.label(rest, structure=_EIGHT)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    limit_cells = sense_radius_m / frame.resolution_m
    # The distance transform only matters within ``limit_cells`` of the frontier left: run it
    # on that window (a cell's nearest C-space cell within the limit lies inside it).
    rr, cc = np.nonzero(rest)
    pad = math.ceil(limit_cells) + 1
    top, left = max(int(rr.min()) - pad, 0), max(int(cc.min()) - pad, 0)
    bottom = min(int(rr.max()) + pad + 1, rest.shape[0])
    right = min(int(cc.max()) + pad + 1, rest.shape[1])
    window = ~config_free[top:bottom, left:right]
    if window.all():
        return []
    dist, (ir, ic) = ndimage.distance_transform_edt(window, return_indices=True)
    rows, cols = np.nonzero(rest[top:bottom, left:right] & (dist <= limit_cells))
    lab = labels[rows + top, cols + left]
    keep = sizes[lab] >= min_cells
    rows, cols, lab = rows[keep], cols[keep], lab[keep]
    order = np.lexsort((dist[rows, cols], lab))
    # The sight checks of the candidates, nearest first per piece, in one numba pass.
    picked = tk.fallback_pick_kernel(
        rows, cols, lab, order, ir, ic, ~free[top:bottom, left:right], tries_per_piece
    )
    targets = []
    for tr, tc, k in picked.tolist():
        x, y = frame.cell_to_world(tr + top, tc + left)
        targets.append(((float(x), float(y)), int(sizes[k])))
    targets.sort(key=lambda t: -t[1])
    return targets


def plan_path(
    graph: nx.Graph,
    start_links: list[tuple[object, float]],
    start_xy_m: tuple[float, float],
    goals: dict,
    *,
    extra_goals: dict | None = None,
    unknown_bonus_m: float = 0.0,
) -> PlannedPath | None:
    """A* from the robot to the best goal (shortest path; ties to more unexplored space).

    Parameters
    ----------
    graph : networkx.Graph
        A simple graph (:func:`as_simple_graph`) with ``x``, ``y`` node and ``length_m`` edge
        attributes; not modified.
    start_links : list of (node, distance_m)
        :func:`join_candidates` of the robot's position.
    start_xy_m : tuple of float
        The robot's position.
    goals : dict
        ``{node: unexplored count}`` (:func:`goal_node_scores`).
    extra_goals : dict, optional
        Fallback goals ``{target_id: ((x, y), count, links)}`` with ``links`` from
        :func:`join_candidates`, or ``(node, length_m, via)`` from
        :func:`join_by_grid_path` (``via``: corner points from the node to the target).
    unknown_bonus_m : float
        Weight of a goal's virtual edge ranges over ``[0, unknown_bonus_m]``, zero for the goal
        with the most unexplored cells: a metric tie-break, not a detour budget.

    Returns
    -------
    PlannedPath or None
        ``None`` when no goal is reachable from the robot.
    """
    extra_goals = extra_goals or {}
    if not start_links or not (goals or extra_goals):
        return None
    work = graph.copy()
    work.add_node(ROBOT, x=start_xy_m[0], y=start_xy_m[1])
    for node, dist in start_links:
        work.add_edge(ROBOT, node, length_m=dist)
    via_points: dict = {}
    for target, (xy, _count, links) in extra_goals.items():
        work.add_node(target, x=xy[0], y=xy[1])
        for link in links:
            node, dist = link[0], link[1]
            work.add_edge(target, node, length_m=dist)
            if len(link) > 2 and link[2]:
                via_points[(node, target)] = tuple(link[2])
    scores = {**goals, **{t: c for t, (_xy, c, _l) in extra_goals.items()}}
    top = max(scores.values())
    goal_xy = []
    for goal, count in scores.items():
        work.add_edge(goal, SUPER_GOAL, length_m=unknown_bonus_m * (1.0 - count / top))
        goal_xy.append((work.nodes[goal]["x"], work.nodes[goal]["y"]))
    goal_arr = np.array(goal_xy, dtype=float)
    cache: dict = {SUPER_GOAL: 0.0}

    def heuristic(node: object, _target: object) -> float:
        # Euclidean distance to the nearest goal: the super goal lies behind some goal g,
        # so the true remaining cost is at least |node - g| >= this minimum (admissible).
        h = cache.get(node)
        if h is None:
            attrs = work.nodes[node]
            h = float(np.min(np.hypot(goal_arr[:, 0] - attrs["x"], goal_arr[:, 1] - attrs["y"])))
            cache[node] = h
        return h

    try:
        nodes = nx.astar_path(work, ROBOT, SUPER_GOAL, heuristic=heuristic, weight="length_m")
    except nx.NetworkXNoPath:
        return None
    nodes = nodes[1:-1]  # drop the robot and the super goal
    length = 0.0
    prev = ROBOT
    for node in nodes:
        length += work.edges[prev, node]["length_m"]
        prev = node
    waypoints_list: list[tuple[float, float]] = []
    prev = ROBOT
    for n in nodes:
        waypoints_list.extend(via_points.get((prev, n), ()))
        waypoints_list.append((float(work.nodes[n]["x"]), float(work.nodes[n]["y"])))
        prev = n
    waypoints = tuple(waypoints_list)
    return PlannedPath(
        waypoints_xy_m=waypoints,
        nodes=tuple(nodes),
        goal=nodes[-1],
        goal_xy_m=waypoints[-1],
        length_m=float(length),
    )

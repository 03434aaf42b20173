"""Exploration by the topological graph: the paper's method (Szabo, section 3.4).

Two behaviours alternate:

- **normal move** (:func:`toponav.explore.motion.normal_move`): straight ahead, turning away
  from what the sonars see. It runs while the explored area grows: at least
  ``growth_min_cells`` newly classified cells over the last ``growth_window_s`` seconds.
- **graph navigation**: when the growth stalls, the graph of the explored free space is built
  (:func:`toponav.topology.build_graph` on the configuration space: known free cells shrunk by
  the body radius plus ``clearance_margin_m``, with ``unknown`` so that edges running into
  unexplored space are pruned), A* finds the shortest path to a *goal node* (a node with
  unexplored space within sensing range), and the robot turns to each next node and drives
  straight to it (:func:`toponav.explore.motion.follow_step`). On arrival, normal move again.

Termination: ``complete`` when no goal node (nor fallback goal) is reachable from the robot;
``stuck`` when the explored area has not grown for ``stuck_timeout_s``. The harness adds
``timeout``.

Recovery: when the sonars see an obstacle on the segment ahead, or a periodic check finds the
next segment no longer clear in the current grid (the world changed under the plan, e.g. a door
closed), the robot stops and replans on a fresh graph; it never pushes on into the wall.
Oscillation guards: a frontier cell that stays unknown while the robot spends
``give_up_exposure_s`` in total within ``give_up_radius_fraction`` of the sensing radius of it
is given up (the sonars cannot classify it: a speck at a wall, a cell in a sonar shadow), so
the robot does not return to it for ever; repeated blocked replans in a short time fall back to
normal move.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from toponav.errors import InvalidParameterError
from toponav.explore import graph_nav as gn
from toponav.explore.base import ExplorerStats, ExplorerStatus
from toponav.explore.behaviours import sonar_geometry
from toponav.explore.motion import FollowParams, NormalMoveParams, follow_step, normal_move
from toponav.mapping import OccupancyGrid
from toponav.raycast import segment_is_clear
from toponav.robot import RobotSpec
from toponav.types import Command, Observation
from toponav.world.reachability import body_footprint, configuration_free


@dataclass(frozen=True)
class TopologicalParams:
    """Parameters of :class:`TopologicalExplorer` (units in the names).

    Parameters
    ----------
    growth_window_s : float
        Window over which the growth of the explored area is measured (simulated seconds);
        also the shortest stretch of normal move between two graph navigations.
    growth_min_cells : int or None
        Normal move continues while at least this many cells became known over the window.
        ``None``: ``growth_min_fraction`` of the most the sonars can reveal in the window (a
        strip ``2 (sonar range + body radius)`` wide at top speed), in cells of the grid.
    growth_min_fraction : float
        See ``growth_min_cells``.
    growth_sample_s : float
        How often the explored area is sampled (seconds).
    clearance_margin_m : float
        Added to the body radius when shrinking known free space into configuration space.
    goal_radius_m : float or None
        Radius of the disc around a node in which frontier cells make it a goal; ``None``:
        ``goal_radius_fraction`` of (sonar range + body radius).
    goal_radius_fraction : float
        See ``goal_radius_m``.
    min_goal_cells : int
        Fewest frontier cells in that disc for a goal node (and in a frontier piece for a
        fallback goal).
    min_frontier_piece_cells : int
        Frontier pieces (8-connected) smaller than this are ignored: unresolved specks on
        wall surfaces, not unexplored space.
    unknown_bonus_m : float
        Tie-break: a goal with fewer unexplored cells counts up to this much longer.
    join_candidates : int
        How many nearest nodes are tried when joining the robot (or a fallback goal) to the
        graph by a straight clear line.
    give_up_exposure_s : float
        A frontier cell still unknown after this much time (simulated seconds, summed over
        visits) close to the robot is given up.
    give_up_radius_fraction : float
        "Close": within this fraction of (sonar range + body radius) of the robot centre.
    recheck_period_s : float
        How often the rest of the current segment is checked against the current grid.
    replan_burst : int
        This many blocked replans within ``growth_window_s`` fall back to normal move.
    stuck_timeout_s : float
        ``stuck`` when for this long (simulated seconds) the explored area has not grown and
        no frontier cell was given up.
    follow : FollowParams
        Node-to-node following (arrival tolerance, turning, blocking distance).
    normal : NormalMoveParams
        Normal move (avoidance distances and gains).
    graph_options : tuple of (str, value)
        Extra keyword arguments for :func:`toponav.topology.build_graph`.
    """

    growth_window_s: float = 4.0
    growth_min_cells: int | None = None
    growth_min_fraction: float = 0.25
    growth_sample_s: float = 0.25
    clearance_margin_m: float = 0.008
    goal_radius_m: float | None = None
    goal_radius_fraction: float = 0.85
    min_goal_cells: int = 5
    min_frontier_piece_cells: int = 5
    unknown_bonus_m: float = 0.05
    join_candidates: int = 6
    give_up_exposure_s: float = 1.0
    give_up_radius_fraction: float = 0.85
    recheck_period_s: float = 0.5
    replan_burst: int = 4
    stuck_timeout_s: float = 180.0
    follow: FollowParams = field(default_factory=FollowParams)
    normal: NormalMoveParams = field(default_factory=NormalMoveParams)
    graph_options: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        for name in (
            "growth_window_s",
            "growth_sample_s",
            "recheck_period_s",
            "stuck_timeout_s",
            "give_up_exposure_s",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"{name} must be > 0 seconds, got {value!r}")
        for name in ("growth_min_fraction", "goal_radius_fraction", "give_up_radius_fraction"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0 < value <= 1):
                raise InvalidParameterError(f"{name} must be in (0, 1], got {value!r}")
        for name in ("clearance_margin_m", "unknown_bonus_m"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InvalidParameterError(f"{name} must be >= 0 metres, got {value!r}")
        for name in (
            "min_goal_cells",
            "min_frontier_piece_cells",
            "join_candidates",
            "replan_burst",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise InvalidParameterError(f"{name} must be an int >= 1, got {value!r}")
        if self.growth_min_cells is not None and not (
            isinstance(self.growth_min_cells, int) and self.growth_min_cells >= 0
        ):
            raise InvalidParameterError(
                f"growth_min_cells must be None or an int >= 0, got {self.growth_min_cells!r}"
            )
        if self.goal_radius_m is not None and not self.goal_radius_m > 0:
            raise InvalidParameterError(f"goal_radius_m must be > 0, got {self.goal_radius_m!r}")
        if isinstance(self.follow, dict):
            object.__setattr__(self, "follow", FollowParams(**self.follow))
        if isinstance(self.normal, dict):
            object.__setattr__(self, "normal", NormalMoveParams(**self.normal))
        object.__setattr__(self, "graph_options", tuple(dict(self.graph_options).items()))


@dataclass
class _Plan:
    """The path being followed (the explorer's only plan state)."""

    path: gn.PlannedPath
    index: int = 0
    next_check_s: float = 0.0
    goal_cells: int = 0  # frontier cells near the goal when it was chosen


class TopologicalExplorer:
    """The paper's topological explorer (see the module docstring).

    Parameters
    ----------
    **params
        Fields of :class:`TopologicalParams`.
    """

    name = "topological"

    def __init__(self, **params: Any) -> None:
        self.params = TopologicalParams(**params)
        self._robot: RobotSpec | None = None

    # -- the Explorer protocol ----------------------------------------------------------------
    def reset(self, robot: RobotSpec) -> None:
        """Forget every plan and counter; ``robot`` is the body being driven."""
        self._robot = robot
        self._geometry = sonar_geometry(robot)
        self._frame = None
        self._status = ExplorerStatus()
        self._mode = "normal"
        self._plan: _Plan | None = None
        self._turn = 0
        self._samples: list[tuple[float, int]] = []
        self._next_sample_s = -math.inf
        self._phase_start_s = 0.0
        self._last_growth_s = 0.0
        self._best_known = -1
        self._blocked_times: list[float] = []
        self._decisions = 0
        self._planning_wall_s = 0.0
        self._rebuilds: list[tuple[float, int, int]] = []
        self._events: dict[str, int] = {
            "blocked": 0,
            "recheck_blocked": 0,
            "arrived": 0,
            "goal_seen": 0,
            "no_join": 0,
            "fallback_goals": 0,
        }
        self._graph = None
        self._entities = {"grid_cells": 0, "graph_nodes": 0, "graph_edges": 0}

    def decide(self, grid: OccupancyGrid, obs: Observation) -> Command:
        """The next command: follow the plan, normal move, or (on a stall) plan first."""
        if self._robot is None:
            raise InvalidParameterError("call reset(robot) before decide()")
        if self._status.done:
            return Command(0.0, 0.0)
        if self._frame is None:
            self._setup(grid)
        t = obs.t_s
        if t >= self._next_sample_s:
            self._sample_growth(grid, obs)
            if t - self._last_growth_s > self.params.stuck_timeout_s:
                self._finish(
                    "stuck",
                    f"the explored area has not grown for {self.params.stuck_timeout_s:.0f} s "
                    "(and no unobservable frontier was given up)",
                )
                return Command(0.0, 0.0)
        if self._mode == "follow":
            command = self._follow(grid, obs)
            if command is not None:
                return command
        if self._stalled(t):
            if self._replan(grid, obs):
                command = self._follow(grid, obs)
                if command is not None:
                    return command
            if self._status.done:
                return Command(0.0, 0.0)
        command, self._turn = normal_move(
            obs.ranges_m, self._robot, self._geometry, self.params.normal, self._turn
        )
        return command

    @property
    def status(self) -> ExplorerStatus:
        """Running, or done with the reason in words."""
        return self._status

    @property
    def stats(self) -> ExplorerStats:
        """Graph builds, planning time, entity counts (Table 2) and the rebuild history."""
        return ExplorerStats(
            decisions=self._decisions,
            planning_wall_s=self._planning_wall_s,
            entities=dict(self._entities),
            extra={
                "rebuilds": list(self._rebuilds),
                "events": dict(self._events),
                "params": _jsonable(asdict(self.params)),
            },
        )

    def snapshot(self) -> dict[str, Any]:
        """The last graph, the path being followed and its goal, for pictures."""
        plan = self._plan
        return {
            "graph": self._graph,
            "path": [] if plan is None else [list(p) for p in plan.path.waypoints_xy_m],
            "goal": None if plan is None else list(plan.path.goal_xy_m),
            "given_up": None if self._frame is None else self._ignored.copy(),
        }

    # -- alternation ---------------------------------------------------------------------------
    def _setup(self, grid: OccupancyGrid) -> None:
        robot, p = self._robot, self.params
        self._frame = grid.frame
        res = grid.frame.resolution_m
        sense_m = robot.sonar.range_m + robot.body_radius_m
        self._sense_m = sense_m
        self._goal_radius_m = p.goal_radius_m or p.goal_radius_fraction * sense_m
        if p.growth_min_cells is None:
            best_cells = 2.0 * sense_m * robot.max_speed_mps * p.growth_window_s / (res * res)
            self._growth_min = round(p.growth_min_fraction * best_cells)
        else:
            self._growth_min = p.growth_min_cells
        self._config_radius_cells = (robot.body_radius_m + p.clearance_margin_m) / res
        self._body_radius_cells = robot.body_radius_m / res
        self._footprint = body_footprint(self._body_radius_cells)
        self._exposure_s = np.zeros(grid.shape, dtype=np.float32)
        self._near_dr, self._near_dc = gn.disc_offsets(p.give_up_radius_fraction * sense_m / res)
        self._ignored = np.zeros(grid.shape, dtype=bool)
        self._n_given_up = 0
        self._goal_dr, self._goal_dc = gn.disc_offsets(self._goal_radius_m / res)

    def _sample_growth(self, grid: OccupancyGrid, obs: Observation) -> None:
        t = obs.t_s
        if self._samples:
            self._expose(grid, obs.pose.x_m, obs.pose.y_m, t - self._samples[-1][0])
        known = grid.known_count()
        self._samples.append((t, known))
        self._next_sample_s = t + self.params.growth_sample_s
        # Keep a little more than one window of samples.
        horizon = t - self.params.growth_window_s - 2 * self.params.growth_sample_s
        while len(self._samples) > 2 and self._samples[1][0] < horizon:
            self._samples.pop(0)
        # Progress for the stuck test: ``min_goal_cells`` more known cells than ever before
        # (the last goals of an almost explored arena add only a few cells each), or more
        # frontier cells given up (the explorer is working through its goals; both counts
        # only grow and are bounded, so this cannot postpone "stuck" for ever).
        progress = known + self._n_given_up
        if self._best_known < 0 or progress >= self._best_known + self.params.min_goal_cells:
            self._last_growth_s = t
            self._best_known = progress

    def _stalled(self, t: float) -> bool:
        """Normal move has run a whole window and the explored area grew too little."""
        window = self.params.growth_window_s
        if t - self._phase_start_s < window or not self._samples:
            return False
        t_now, k_now = self._samples[-1]
        past = [k for (ts, k) in self._samples if ts <= t_now - window]
        return bool(past) and k_now - past[-1] < self._growth_min

    def _to_normal(self, t: float) -> None:
        self._mode = "normal"
        self._plan = None
        self._turn = 0
        self._phase_start_s = t

    def _finish(self, state: str, reason: str) -> None:
        self._mode = "done"
        self._plan = None
        self._status = ExplorerStatus(state, reason)  # type: ignore[arg-type]

    # -- following -------------------------------------------------------------------------------
    def _follow(self, grid: OccupancyGrid, obs: Observation) -> Command | None:
        """One step along the plan; ``None`` when the plan ended and normal move takes over."""
        plan = self._plan
        t = obs.t_s
        if plan is None:
            self._to_normal(t)
            return None
        index, command, event = follow_step(
            plan.path.waypoints_xy_m,
            plan.index,
            obs.pose,
            obs.ranges_m,
            robot=self._robot,
            geometry=self._geometry,
            params=self.params.follow,
        )
        plan.index = index
        if event == "arrived":
            self._events["arrived"] += 1
            self._to_normal(t)
            return None
        if event == "driving" and t >= plan.next_check_s:
            plan.next_check_s = t + self.params.recheck_period_s
            if self._goal_explored(grid, plan):
                self._events["goal_seen"] += 1
                self._to_normal(t)
                return None
            if not self._segment_still_clear(grid, obs, plan):
                self._events["recheck_blocked"] += 1
                event = "blocked"
        if event == "blocked":
            self._events["blocked"] += 1
            self._blocked_times = [
                s for s in self._blocked_times if t - s < self.params.growth_window_s
            ]
            self._blocked_times.append(t)
            if len(self._blocked_times) >= self.params.replan_burst:
                # The map keeps changing under every new plan: explore locally for a while.
                self._blocked_times.clear()
                self._to_normal(t)
                return None
            if self._replan(grid, obs):
                return self._follow_once(obs)
            if self._status.done:
                return Command(0.0, 0.0)
            self._to_normal(t)
            return None
        return command

    def _follow_once(self, obs: Observation) -> Command:
        """The first step of a fresh plan (no second replan in the same step)."""
        plan = self._plan
        assert plan is not None
        index, command, event = follow_step(
            plan.path.waypoints_xy_m,
            plan.index,
            obs.pose,
            obs.ranges_m,
            robot=self._robot,
            geometry=self._geometry,
            params=self.params.follow,
        )
        plan.index = index
        return command if event == "driving" else Command(0.0, 0.0)

    def _goal_explored(self, grid: OccupancyGrid, plan: _Plan) -> bool:
        """True when the goal has (almost) no frontier left near it, seen on the way there.

        "Almost": fewer than ``min_goal_cells``, or none for a fallback goal that had fewer
        to begin with (its frontier piece may lie mostly outside the disc).
        """
        count = self._frontier_near(grid, plan.path.goal_xy_m)
        return count < min(self.params.min_goal_cells, max(plan.goal_cells, 1))

    def _frontier_near(self, grid: OccupancyGrid, xy_m: tuple[float, float]) -> int:
        xy = np.array([xy_m], dtype=float)
        return int(gn.count_in_discs(self._frontier(grid), grid.frame, xy, self._goal_radius_m)[0])

    def _segment_still_clear(self, grid: OccupancyGrid, obs: Observation, plan: _Plan) -> bool:
        """Whether the body can still drive from here to the next waypoint in the current grid.

        Only known obstacles count (grown by the body radius), in a window around the segment,
        so the check costs a few hundred cells rather than the whole grid.
        """
        if plan.index >= len(plan.path.waypoints_xy_m):
            return True
        frame = grid.frame
        x1, y1 = plan.path.waypoints_xy_m[plan.index]
        u0, v0 = (float(a) for a in frame.world_to_image(obs.pose.x_m, obs.pose.y_m))
        u1, v1 = (float(a) for a in frame.world_to_image(x1, y1))
        k = self._footprint.shape[0] // 2 + 1
        r0 = max(int(min(v0, v1)) - k, 0)
        r1 = min(int(max(v0, v1)) + k + 1, frame.rows)
        c0 = max(int(min(u0, u1)) - k, 0)
        c1 = min(int(max(u0, u1)) + k + 1, frame.cols)
        window = grid.log_odds[r0:r1, c0:c1] > grid.model.occupied_threshold
        if not window.any():
            return True
        blocked = ndimage.binary_dilation(window, structure=self._footprint)
        # The robot's own cell may touch a grown obstacle (it drives close to walls in
        # normal move); start the test a body radius along the segment.
        length = math.hypot(u1 - u0, v1 - v0)
        skip = min(self._body_radius_cells * 0.5, length) / max(length, 1e-9)
        us, vs = u0 + (u1 - u0) * skip, v0 + (v1 - v0) * skip
        return segment_is_clear(blocked, us - c0, vs - r0, u1 - c0, v1 - r0)

    def _expose(self, grid: OccupancyGrid, x_m: float, y_m: float, dt_s: float) -> None:
        """Add ``dt_s`` of exposure to the frontier cells near the robot; give up stale ones.

        Works on a window around the robot only (a few hundred cells per sample).
        """
        frame = grid.frame
        r, c = (int(a) for a in frame.world_to_cell(x_m, y_m))
        k = int(np.max(np.abs(self._near_dr))) + 1 if self._near_dr.size else 1
        r0, r1 = max(r - k, 0), min(r + k + 1, frame.rows)
        c0, c1 = max(c - k, 0), min(c + k + 1, frame.cols)
        lo = grid.log_odds[r0:r1, c0:c1]
        free = lo < grid.model.free_threshold
        unknown = ~free & (lo <= grid.model.occupied_threshold)
        frontier = gn.frontier_mask(free, unknown)
        rr, cc = r + self._near_dr, c + self._near_dc
        ok = (rr >= r0) & (rr < r1) & (cc >= c0) & (cc < c1)
        rr, cc = rr[ok], cc[ok]
        hit = frontier[rr - r0, cc - c0]
        rr, cc = rr[hit], cc[hit]
        self._exposure_s[rr, cc] += dt_s
        stale = self._exposure_s[rr, cc] >= self.params.give_up_exposure_s
        self._n_given_up += int(np.count_nonzero(stale & ~self._ignored[rr, cc]))
        self._ignored[rr, cc] |= stale

    def _frontier(self, grid: OccupancyGrid):
        return gn.frontier_mask(
            grid.free_mask(),
            grid.unknown_mask(),
            self._ignored,
            min_piece_cells=self.params.min_frontier_piece_cells,
        )

    # -- planning --------------------------------------------------------------------------------
    def _replan(self, grid: OccupancyGrid, obs: Observation) -> bool:
        """Build the graph, choose a goal, plan A*; ``True`` when a path is being followed."""
        from toponav.topology import build_graph  # noqa: PLC0415 - heavy, only when planning

        t = obs.t_s
        wall0 = time.perf_counter()
        free = grid.free_mask()
        unknown = ~(free | grid.occupied_mask())
        config = configuration_free(~free, self._config_radius_cells)
        topo = build_graph(config, grid.frame, unknown=unknown, **dict(self.params.graph_options))
        graph = gn.as_simple_graph(topo)
        self._graph = topo
        self._decisions += 1
        n_nodes, n_edges = graph.number_of_nodes(), graph.number_of_edges()
        self._rebuilds.append((float(t), n_nodes, n_edges))
        self._entities = {
            "grid_cells": int(np.count_nonzero(config)),
            "graph_nodes": n_nodes,
            "graph_edges": n_edges,
        }
        frontier = gn.frontier_mask(
            free, unknown, self._ignored, min_piece_cells=self.params.min_frontier_piece_cells
        )
        path = self._choose_path(
            graph, frontier=frontier, free=free, config=config, grid=grid, obs=obs
        )
        self._planning_wall_s += time.perf_counter() - wall0
        if path is not None:
            self._mode = "follow"
            goal_cells = int(
                gn.count_in_discs(
                    frontier, grid.frame, np.array([path.goal_xy_m]), self._goal_radius_m
                )[0]
            )
            self._plan = _Plan(path, 0, t + self.params.recheck_period_s, goal_cells)
            return True
        if self._no_join:
            # The robot sees no node in a straight line: move on and try again later.
            self._events["no_join"] += 1
            self._to_normal(t)
            return False
        n_unknown = int(np.count_nonzero(unknown))
        n_frontier = int(np.count_nonzero(frontier))
        self._finish(
            "complete",
            f"no reachable goal remains: {n_unknown} cells are still unknown "
            f"({n_frontier} of them next to explored free space, "
            f"{int(np.count_nonzero(self._ignored))} given up as unobservable), "
            "none reachable or observable from the graph",
        )
        return False

    def _choose_path(self, graph, *, frontier, free, config, grid, obs) -> gn.PlannedPath | None:
        p = self.params
        frame = grid.frame
        ids, xy = gn.node_arrays(graph)
        goals = gn.goal_node_scores(
            graph, frontier, frame, radius_m=self._goal_radius_m, min_cells=p.min_goal_cells
        )
        robot_xy = (obs.pose.x_m, obs.pose.y_m)
        # Join the robot through known free space first; a robot pressed against a wall
        # (normal move) may only have clear lines through cells next to known obstacles.
        self._no_join = False
        links: list = []
        for blocked in (
            ~configuration_free(~free, self._body_radius_cells),
            ~configuration_free(grid.occupied_mask(), self._body_radius_cells),
        ):
            r, c = (int(a) for a in frame.world_to_cell(*robot_xy))
            blocked[r, c] = False
            links = gn.join_candidates(
                robot_xy, ids, xy, blocked, frame, max_candidates=p.join_candidates
            )
            if links:
                break
        covered = np.zeros(frame.shape, dtype=bool)
        for n in goals:
            attrs = graph.nodes[n]
            r, c = (int(a) for a in frame.world_to_cell(attrs["x"], attrs["y"]))
            rr, cc = r + self._goal_dr, c + self._goal_dc
            ok = (rr >= 0) & (rr < frame.rows) & (cc >= 0) & (cc < frame.cols)
            covered[rr[ok], cc[ok]] = True
        extra = {}
        targets = gn.fallback_targets(
            frontier,
            config,
            covered,
            frame,
            sense_radius_m=self._goal_radius_m,
            min_cells=p.min_goal_cells,
        )
        for k, (txy, count) in enumerate(targets):
            tlinks = gn.join_candidates(
                txy, ids, xy, ~config, frame, max_candidates=p.join_candidates
            )
            if tlinks:
                extra[("target", k)] = (txy, count, tlinks[:1])
        self._events["fallback_goals"] += len(extra)
        if not links:
            self._no_join = bool(goals or extra)
            return None
        return gn.plan_path(
            graph, links, robot_xy, goals, extra_goals=extra, unknown_bonus_m=p.unknown_bonus_m
        )


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value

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
normal move. Before ``complete``, given-up cells at the edge of a large unknown region (an
entrance the sonars grazed, not a speck in a wall) are re-admitted once, with the unknown
cells just past them passable for planning; fallback goals lie in the robot's own part of
configuration space. On contact in normal move (an obstacle between the sonar cones) the robot
backs off and turns in place; a known wall cell right ahead makes it turn before touching.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from toponav.errors import InvalidParameterError
from toponav.explore import graph_nav as gn
from toponav.explore import plan_kernels as pk
from toponav.explore import topo_kernels as tk
from toponav.explore.base import ExplorerStats, ExplorerStatus
from toponav.explore.behaviours import sonar_geometry
from toponav.explore.motion import follow_step, normal_move, swept_travel_m
from toponav.explore.topo_params import TopologicalParams
from toponav.mapping import OccupancyGrid
from toponav.robot import RobotSpec
from toponav.types import Command, Observation, Pose

# Reversing after a contact: about a centimetre at half speed, back over known free cells.
_CONTACT_BACKOFF_S = 0.25
# Swept travel (body corridor ahead) below which normal move turns first: two steps at speed.
_TOUCH_TRAVEL_M = 0.005


@dataclass
class _Plan:
    """The path being followed (the explorer's only plan state)."""

    path: gn.PlannedPath
    index: int = 0
    next_check_s: float = 0.0
    goal_cells: int = 0  # frontier cells near the goal when it was chosen
    bare: bool = False  # planned on the bare C-space (no margin, no echo cells)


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
        self._clear()

    # -- the Explorer protocol ----------------------------------------------------------------
    def reset(self, robot: RobotSpec) -> None:
        """Forget every plan and counter; ``robot`` is the body being driven."""
        self._robot = robot
        self._geometry = sonar_geometry(robot)
        self._clear()

    def _clear(self) -> None:
        self._frame = None
        self._status = ExplorerStatus()
        self._mode = "normal"
        self._plan: _Plan | None = None
        self._turn = 0
        self._spin_until_s = -math.inf
        self._back_until_s = -math.inf
        self._spin_dir = 1.0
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
            "collided": 0,
            "bare_replans": 0,
            "readmitted": 0,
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
        pose = obs.pose
        geom = self._geometry
        u, v = self._uv(pose.x_m, pose.y_m)
        tk.mark_echoes(
            self._echo,
            obs.ranges_m,
            geom.cos_a,
            geom.sin_a,
            pose.theta_rad,
            u,
            v,
            self._body_radius_cells,
            self._res_m,
            self._echo_range_m,
        )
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
        if obs.collided and self._mode == "normal":
            # Pushing against something the sonars do not see: turn away in place first.
            # Back off along the path just driven (known free) for a moment, then turn.
            rate = self._robot.max_turn_rate_radps
            self._back_until_s = t + _CONTACT_BACKOFF_S
            self._spin_until_s = self._back_until_s + self.params.contact_turn_rad / rate
            self._spin_dir = 1.0 if self._turn >= 0 else -1.0
        elif t >= self._spin_until_s and (
            swept_travel_m(obs.ranges_m, self._geometry, self._robot.body_radius_m)
            < _TOUCH_TRAVEL_M
        ):
            # An echo at touching distance in the body's swept corridor: turn away for a
            # fixed time. Normal move's own turn stops as soon as the way looks clear, but a
            # wall corner echoes on one step and not the next, so it drove into one (maze
            # seed 20, 0.16 s after the start).
            room = np.minimum(obs.ranges_m, self._geometry.range_m)
            left = float(np.sum(room[self._geometry.sin_a > 1e-9]))
            right = float(np.sum(room[self._geometry.sin_a < -1e-9]))
            self._spin_dir = 1.0 if left >= right else -1.0
            self._spin_until_s = t + 0.5 * self.params.contact_turn_rad / (
                self._robot.max_turn_rate_radps
            )
        elif t >= self._spin_until_s and self._front_blocked(grid, pose):
            # A known wall (grid or echo) right in front that the sonars miss (a post
            # between two cones, a corner at a grazing angle): turn before touching it.
            self._spin_until_s = t + 0.5 * self.params.contact_turn_rad / (
                self._robot.max_turn_rate_radps
            )
            self._spin_dir = 1.0 if self._turn >= 0 else -1.0
        if t < self._back_until_s:
            return Command(-0.5 * self._robot.max_speed_mps, 0.0)
        if t < self._spin_until_s:
            return Command(0.0, self._spin_dir * self._robot.max_turn_rate_radps)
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
        """The plan for pictures: graph, path, next waypoint index, goal, given-up cells."""
        plan = self._plan
        return {
            "graph": self._graph,
            "path": [] if plan is None else [list(p) for p in plan.path.waypoints_xy_m],
            "goal": None if plan is None else list(plan.path.goal_xy_m),
            "next_waypoint": 0 if plan is None else plan.index,
            "given_up": None if self._frame is None else self._ignored.copy(),
        }

    def plan_once(self, grid: OccupancyGrid, pose: Pose) -> gn.PlannedPath | None:
        """One topological decision on ``grid`` from ``pose``: graph build, goals, A*.

        For benchmarks and pictures; the plan is not followed (the mode does not change),
        but the graph and the counters are those of a normal rebuild.
        """
        if self._robot is None:
            self.reset(grid.robot)
        if self._frame is None:
            self._setup(grid)
        obs = Observation(0.0, pose, np.full(self._robot.sonar.count, self._robot.sonar.range_m))
        path, _frontier, _unknown = self._plan_on(grid, obs, cautious=True)
        return path

    # -- alternation ---------------------------------------------------------------------------
    def _setup(self, grid: OccupancyGrid) -> None:
        robot, p = self._robot, self.params
        self._frame = grid.frame
        res = grid.frame.resolution_m
        self._res_m = res
        self._origin_xy_m = (float(grid.frame.origin_xy_m[0]), float(grid.frame.origin_xy_m[1]))
        self._rows = grid.frame.rows
        self._echo_range_m = min(self._geometry.range_m, p.echo_mark_range_m)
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
        self._exposure_s = np.zeros(grid.shape, dtype=np.float32)
        self._near_dr, self._near_dc = gn.disc_offsets(p.give_up_radius_fraction * sense_m / res)
        self._ignored = np.zeros(grid.shape, dtype=bool)
        self._n_given_up = 0
        self._echo = np.zeros(grid.shape, dtype=bool)
        self._visits = np.zeros(grid.shape, dtype=np.int16)
        self._readmits = np.zeros(grid.shape, dtype=np.int16)
        self._optimistic = np.zeros(grid.shape, dtype=bool)
        if p.readmit_region_cells is None:
            body_disc_cells = math.pi * self._body_radius_cells**2
            self._readmit_region = max(1, round(8 * body_disc_cells))
        else:
            self._readmit_region = p.readmit_region_cells
        self._readmit_width = max(1, math.ceil(2 * self._body_radius_cells))
        self._goal_dr, self._goal_dc = gn.disc_offsets(self._goal_radius_m / res)

    def _uv(self, x_m: float, y_m: float) -> tuple[float, float]:
        """``frame.world_to_image`` of one point, the same floats without the array calls."""
        ox, oy = self._origin_xy_m
        return (x_m - ox) / self._res_m, self._rows - (y_m - oy) / self._res_m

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
        """Normal move has run a whole window and the explored area grew too little.

        With ``early_stall_s``, a phase younger than the window is judged on the growth
        since it began, against ``early_stall_fraction`` of the same rate.
        """
        window = self.params.growth_window_s
        if not self._samples:
            return False
        elapsed = t - self._phase_start_s
        if elapsed < window:
            early = self.params.early_stall_s
            if early is None or elapsed < early:
                return False
            t_now, k_now = self._samples[-1]
            for ts, k in self._samples:
                if ts >= self._phase_start_s:
                    span = t_now - ts
                    rate = self.params.early_stall_fraction * self._growth_min / window
                    return span >= early - 1e-9 and k_now - k < rate * span
            return False
        t_now, k_now = self._samples[-1]
        # The latest sample a whole window old (samples are in time order).
        for ts, k in reversed(self._samples):
            if ts <= t_now - window:
                return k_now - k < self._growth_min
        return False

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
            self._count_visit(grid, plan.path.goal_xy_m, strikes=3 if plan.bare else 1)
            self._to_normal(t)
            return None
        if obs.collided:
            # Contact: never push on (the sonars missed something); stop and replan.
            self._events["collided"] += 1
            event = "blocked"
        elif event == "driving" and t >= plan.next_check_s:
            plan.next_check_s = t + self.params.recheck_period_s
            if self._goal_explored(grid, plan):
                self._events["goal_seen"] += 1
                # Also a visit: a goal "seen" again and again without being reached is given
                # up like one reached in vain.
                self._count_visit(grid, plan.path.goal_xy_m)
                self._to_normal(t)
                return None
            if not self._segment_still_clear(grid, obs, plan):
                self._events["recheck_blocked"] += 1
                event = "blocked"
        if event == "blocked":
            self._events["blocked"] += 1
            # A blocked attempt counts as a visit of its goal, and a blocked bare-C-space
            # plan as all of them: a goal behind a wall the grid cleared by mistake is given
            # up instead of drawing the robot back for ever.
            self._count_visit(grid, plan.path.goal_xy_m, strikes=3 if plan.bare else 1)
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
        u, v = self._uv(*xy_m)
        return int(
            tk.frontier_count_kernel(
                grid.log_odds,
                self._echo,
                self._ignored,
                u,
                v,
                self._goal_dr,
                self._goal_dc,
                grid.model.free_threshold,
                grid.model.occupied_threshold,
            )
        )

    def _front_blocked(self, grid: OccupancyGrid, pose: Pose) -> bool:
        """Whether a known obstacle cell lies just ahead of the body (about 1 cm of travel).

        The cells near the heading line from half a body radius to a cell past the body
        edge, within 0.7 body radii of it: cells beside the body are never flagged (they
        would be inside it), so driving along a wall is not disturbed.
        """
        u, v = self._uv(pose.x_m, pose.y_m)
        du, dv = math.cos(pose.theta_rad), -math.sin(pose.theta_rad)
        radius = self._body_radius_cells
        a, b = 0.5 * radius, radius + 1.0
        return bool(
            tk.segment_blocked_kernel(
                grid.log_odds,
                self._echo,
                grid.model.occupied_threshold,
                u + a * du,
                v + a * dv,
                u + b * du,
                v + b * dv,
                max(0.7 * radius - 0.7071, 0.0),
            )
        )

    def _segment_still_clear(self, grid: OccupancyGrid, obs: Observation, plan: _Plan) -> bool:
        """Whether the body can still drive from here to the next waypoint in the current grid.

        Known obstacles (occupied cells and echo cells) within a body radius of the segment
        block it; the first half body radius is skipped (the robot may stand close to a wall
        after normal move). A small kernel over the cells around the segment only.
        """
        if plan.index >= len(plan.path.waypoints_xy_m):
            return True
        x1, y1 = plan.path.waypoints_xy_m[plan.index]
        u0, v0 = self._uv(obs.pose.x_m, obs.pose.y_m)
        u1, v1 = self._uv(x1, y1)
        length = math.hypot(u1 - u0, v1 - v0)
        skip = min(self._body_radius_cells * 0.5, length) / max(length, 1e-9)
        return not tk.segment_blocked_kernel(
            grid.log_odds,
            self._echo,
            grid.model.occupied_threshold,
            u0 + (u1 - u0) * skip,
            v0 + (v1 - v0) * skip,
            u1,
            v1,
            self._body_radius_cells,
        )

    def _count_visit(
        self, grid: OccupancyGrid, goal_xy_m: tuple[float, float], strikes: int = 1
    ) -> None:
        """Frontier cells still in the disc of a goal the robot reached count one visit.

        After ``max_goal_visits`` visits they are given up: the guarantee that no goal can
        draw the robot back for ever (exposure alone misses cells at the edge of the disc).
        """
        frame = grid.frame
        r, c = (int(a) for a in frame.world_to_cell(*goal_xy_m))
        rr, cc = r + self._goal_dr, c + self._goal_dc
        ok = (rr >= 0) & (rr < frame.rows) & (cc >= 0) & (cc < frame.cols)
        rr, cc = rr[ok], cc[ok]
        hit = self._frontier(grid)[rr, cc]
        rr, cc = rr[hit], cc[hit]
        self._visits[rr, cc] += strikes
        stale = self._visits[rr, cc] >= self.params.max_goal_visits
        self._n_given_up += int(np.count_nonzero(stale & ~self._ignored[rr, cc]))
        self._ignored[rr, cc] |= stale

    def _expose(self, grid: OccupancyGrid, x_m: float, y_m: float, dt_s: float) -> None:
        """Add ``dt_s`` of exposure to the frontier cells in sight near the robot.

        A frontier cell still unknown after ``give_up_exposure_s`` of exposure is given up.
        "In sight": the straight line from the robot runs through known free cells that never
        echoed, so a cell seen through a wall the grid cleared by mistake gets no exposure.
        """
        u, v = self._uv(x_m, y_m)
        self._n_given_up += tk.expose_kernel(
            grid.log_odds,
            self._echo,
            self._exposure_s,
            self._ignored,
            u,
            v,
            self._near_dr,
            self._near_dc,
            grid.model.free_threshold,
            grid.model.occupied_threshold,
            dt_s,
            self.params.give_up_exposure_s,
        )

    def _frontier(self, grid: OccupancyGrid):
        return gn.frontier_mask(
            grid.free_mask(),
            grid.unknown_mask(),
            self._ignored,
            min_piece_cells=self.params.min_frontier_piece_cells,
        )

    # -- planning --------------------------------------------------------------------------------
    def _replan(self, grid: OccupancyGrid, obs: Observation) -> bool:
        """Build the graph, choose a goal, plan A*; ``True`` when a path is being followed.

        First on the cautious configuration space (body radius + ``clearance_margin_m``,
        echo cells as obstacles); when that reaches no goal, once more on the bare one (body
        radius only, grid obstacles only): a tight door that the margin or a stray echo
        closes must not end the exploration. Only when both reach nothing is the arena
        ``complete``.
        """
        t = obs.t_s
        wall0 = time.perf_counter()
        while True:
            path, frontier, unknown = self._plan_on(grid, obs, cautious=True)
            bare = False
            if path is None and not self._no_join:
                self._events["bare_replans"] += 1
                bare = True
                path, frontier, unknown = self._plan_on(grid, obs, cautious=False)
            # Nothing reachable: before "complete", take back given-up cells at the edge of a
            # large unknown region (each only ``max_readmissions`` times, so this ends).
            if path is not None or self._no_join or not self._readmit(grid):
                break
        self._planning_wall_s += time.perf_counter() - wall0
        if path is not None:
            self._mode = "follow"
            # Counted like the on-the-way check counts it (_goal_explored), so the two agree.
            goal_cells = self._frontier_near(grid, path.goal_xy_m)
            self._plan = _Plan(path, 0, t + self.params.recheck_period_s, goal_cells, bare)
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

    def _readmit(self, grid: OccupancyGrid) -> bool:
        """Re-admit given-up frontier cells that border genuinely unexplored space.

        The give-up rules (exposure, visits) cannot tell a speck the sonars never resolve
        (inside or behind a wall, at a corner) from the entrance of an unexplored quarter
        that happened to stay unknown while the robot was near. The grid can, once nothing
        else is left: a cell is re-admitted when it is unknown, next to known free space, in
        an 8-connected unknown region of at least ``readmit_region_cells`` cells, and in a
        frontier piece (given-up cells included) at least a body diameter long. Its exposure
        and visit counts start again. ``True`` when any cell was re-admitted.
        """
        unknown = grid.unknown_mask()
        frontier = unknown & gn.dilate8(grid.free_mask())
        cand = frontier & self._ignored & (self._readmits < self.params.max_readmissions)
        if not cand.any():
            return False
        eight = np.ones((3, 3), dtype=bool)
        regions, _ = ndimage.label(unknown, structure=eight)
        region_cells = np.bincount(regions.ravel())
        region_cells[0] = 0
        pieces, _ = ndimage.label(frontier, structure=eight)
        piece_cells = np.bincount(pieces.ravel())
        piece_cells[0] = 0
        take = (
            cand
            & (region_cells[regions] >= self._readmit_region)
            & (piece_cells[pieces] >= self._readmit_width)
        )
        n = int(np.count_nonzero(take))
        if n == 0:
            return False
        self._ignored[take] = False
        self._visits[take] = 0
        self._exposure_s[take] = 0.0
        self._readmits[take] += 1
        near = take
        for _ in range(self._readmit_width):
            near = gn.dilate8(near)
        self._optimistic |= near
        self._events["readmitted"] += n
        return True

    def _plan_on(self, grid: OccupancyGrid, obs: Observation, *, cautious: bool):
        """One graph build + goal choice + A* on the cautious or the bare C-space."""
        from toponav.topology import build_graph  # noqa: PLC0415 - heavy, only when planning

        free = grid.free_mask()
        occupied = grid.occupied_mask()
        unknown = ~(free | occupied)
        radius = self._config_radius_cells if cautious else self._body_radius_cells
        if cautious:
            # Plan on the free cells minus every cell that echoed (topo_kernels.mark_echoes).
            free = free & ~self._echo
            occupied = occupied | self._echo
        # Unknown cells just past a re-admitted frontier count as free for the C-space: a
        # narrow known strip through an opening (sonar cones see little through it) must not
        # keep the robot out of sonar range of the unexplored space behind it. The sonars
        # still guard the drive in (a wall there blocks the plan and counts as a visit).
        passable = free | (self._optimistic & unknown)
        config = pk.config_free_fast(~passable, radius)
        topo = build_graph(config, grid.frame, unknown=unknown, **dict(self.params.graph_options))
        graph = gn.as_simple_graph(topo)
        self._graph = topo
        self._decisions += 1
        n_nodes, n_edges = graph.number_of_nodes(), graph.number_of_edges()
        self._rebuilds.append((float(obs.t_s), n_nodes, n_edges))
        self._entities = {
            "grid_cells": int(np.count_nonzero(config)),
            "graph_nodes": n_nodes,
            "graph_edges": n_edges,
        }
        frontier = gn.frontier_mask(
            free, unknown, self._ignored, min_piece_cells=self.params.min_frontier_piece_cells
        )
        path = self._choose_path(
            graph,
            frontier=frontier,
            free=passable,
            occupied=occupied,
            config=config,
            grid=grid,
            obs=obs,
        )
        return path, frontier, unknown

    def _choose_path(
        self, graph, *, frontier, free, occupied, config, grid, obs
    ) -> gn.PlannedPath | None:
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
        for mask_of in (lambda: ~free, lambda: occupied):
            blocked = ~pk.config_free_fast(mask_of(), self._body_radius_cells)
            r, c = (int(a) for a in frame.world_to_cell(*robot_xy))
            blocked[r, c] = False
            links = gn.join_candidates(
                robot_xy, ids, xy, blocked, frame, max_candidates=p.join_candidates
            )
            if links:
                break
        covered = np.zeros(frame.shape, dtype=bool)
        if links:
            # Fallback targets only in the robot's part of C-space: the nearest C-space cell of
            # a frontier seen through a door is often a small island of known free space
            # inside the unexplored room, which no path reaches (the "complete" of office
            # seed 9 at coverage 0.88), while a reachable cell in front of the door would do.
            config = _reachable_part(config, graph, links, robot_xy, frame)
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
            free=free,
            sense_radius_m=p.fallback_radius_fraction * self._sense_m,
            min_cells=p.min_goal_cells,
        )
        grid_joins = 0
        for k, (txy, count) in enumerate(targets):
            tlinks = gn.join_candidates(
                txy, ids, xy, ~config, frame, max_candidates=p.join_candidates
            )
            if tlinks:
                extra[("target", k)] = (txy, count, tlinks[:1])
            elif grid_joins < 3:
                # Behind a door the pruned graph does not reach: join through C-space.
                grid_joins += 1
                joined = gn.join_by_grid_path(txy, ids, xy, config, frame)
                if joined is not None:
                    extra[("target", k)] = (txy, count, [joined])
        self._events["fallback_goals"] += len(extra)
        if not links:
            self._no_join = bool(goals or extra)
            return None
        path = gn.plan_path(
            graph, links, robot_xy, goals, extra_goals=extra, unknown_bonus_m=p.unknown_bonus_m
        )
        if path is not None and p.shortcut_waypoints:
            path = gn.shortcut_path(path, robot_xy, ~config, frame)
        return path


def _reachable_part(config, graph, links, robot_xy, frame):
    """The 8-connected components of ``config`` holding the robot or a node it joins."""
    labels, _ = ndimage.label(config, structure=np.ones((3, 3), dtype=bool))
    keep = set()
    r, c = (int(a) for a in frame.world_to_cell(*robot_xy))
    if 0 <= r < frame.rows and 0 <= c < frame.cols:
        keep.add(int(labels[r, c]))
    for node, _dist in links:
        attrs = graph.nodes[node]
        r, c = (int(a) for a in frame.world_to_cell(attrs["x"], attrs["y"]))
        if 0 <= r < frame.rows and 0 <= c < frame.cols:
            keep.add(int(labels[r, c]))
    keep.discard(0)
    return np.isin(labels, list(keep)) if keep else config


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value

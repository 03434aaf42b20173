"""The interface every planner implements, so the harness treats them all alike.

The episode loop (``toponav.experiment.episode``) does, every simulator step::

    obs = sim.step(command)
    grid.update(obs.pose, obs.ranges_m)
    command = explorer.decide(grid, obs)
    if explorer.status.done: stop

An explorer decides how often it replans (a cost matrix or a graph is not rebuilt every
32 ms); ``decide`` must stay cheap on the steps where it only follows its plan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol, runtime_checkable

if TYPE_CHECKING:
    from toponav.mapping import OccupancyGrid
    from toponav.robot import RobotSpec
    from toponav.types import Command, Observation

ExplorerState = Literal["running", "complete", "stuck"]


@dataclass(frozen=True)
class ExplorerStatus:
    """Whether an explorer is done, and why, in words.

    Attributes
    ----------
    state : {"running", "complete", "stuck"}
        ``complete``: no reachable unexplored goal remains. ``stuck``: no progress for the
        explorer's progress timeout.
    reason : str
        A sentence for ``result.json``'s ``reason``.
    """

    state: ExplorerState = "running"
    reason: str = ""

    @property
    def done(self) -> bool:
        """True once the explorer has stopped for good."""
        return self.state != "running"


@dataclass(frozen=True)
class ExplorerStats:
    """Counters the harness copies into ``result.json``.

    Attributes
    ----------
    decisions : int
        Number of plan computations (cost matrices, graph builds, frontier searches).
    planning_wall_s : float
        Wall-clock seconds spent computing plans.
    entities : dict
        ``grid_cells``, ``graph_nodes``, ``graph_edges`` of the last plan (0 where none).
    extra : dict
        Planner-specific numbers (e.g. value-iteration sweeps, graph rebuild history).
    """

    decisions: int = 0
    planning_wall_s: float = 0.0
    entities: dict[str, int] = field(
        default_factory=lambda: {"grid_cells": 0, "graph_nodes": 0, "graph_edges": 0}
    )
    extra: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Explorer(Protocol):
    """What every planner implements.

    An explorer is built from its parameters and the robot it drives, holds the plan it is
    following, and nothing global. ``decide`` is called once per simulator step.
    """

    name: str

    def reset(self, robot: RobotSpec) -> None:
        """Forget any plan; called by the harness before the first ``decide``."""
        ...

    def decide(self, grid: OccupancyGrid, obs: Observation) -> Command:
        """Return the next velocity command given the current map and observation."""
        ...

    @property
    def status(self) -> ExplorerStatus:
        """Running, or done with a reason."""
        ...

    @property
    def stats(self) -> ExplorerStats:
        """Counters for ``result.json``."""
        ...

    def snapshot(self) -> dict[str, Any]:
        """The plan in use for pictures: e.g. ``{"cost": array}`` or ``{"graph": nx.Graph}``."""
        ...

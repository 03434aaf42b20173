"""Write one run's output folder (design.md section 4).

``DIR/result.json`` (``result_to_dict``), ``DIR/map.yaml`` + ``DIR/map.pgm`` (the learned grid
as a ROS trinary map, ``toponav.mapio``), ``DIR/graph.json`` when the explorer's final plan is
a graph (``toponav.topology``), and pictures: ``trajectory.png`` (path over the learned map),
``cost_matrix.png`` for value iteration (the paper's Fig. 4), ``graph.png`` for the
topological planner.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from toponav.experiment.episode import EpisodeResult, result_to_dict
from toponav.mapio import save_ros_map


def write_run_outputs(
    result: EpisodeResult,
    out_dir: str | Path,
    world: Any = None,
    *,
    pictures: bool = True,
) -> list[Path]:
    """Write ``result``'s files into ``out_dir`` (created if missing).

    Parameters
    ----------
    result : EpisodeResult
        From ``run_episode``; its trace (if recorded) supplies the trajectory picture.
    out_dir : str or Path
        Output folder.
    world : World, optional
        Ground truth, outlined in the pictures.
    pictures : bool
        Also draw the PNG pictures (matplotlib).

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    data = result_to_dict(result)
    result_path = out / "result.json"
    result_path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    written.append(result_path)
    if result.grid is not None:
        yaml_path = save_ros_map(result.grid, out / "map.yaml")
        written += [yaml_path, out / "map.pgm"]
    graph = result.snapshot.get("graph") if result.snapshot else None
    if graph is not None and result.grid is not None:
        from toponav.topology import write_graph_json  # noqa: PLC0415 - only for graph plans

        graph_path = out / "graph.json"
        write_graph_json(graph, result.grid.frame, graph_path)
        written.append(graph_path)
    if pictures and result.grid is not None:
        written += _pictures(result, data, out, world, graph)
    return written


def _pictures(
    result: EpisodeResult, data: dict[str, Any], out: Path, world: Any, graph: Any
) -> list[Path]:
    from toponav.plot.run import (  # noqa: PLC0415 - matplotlib only when drawing
        run_title,
        save_cost_matrix_picture,
        save_trajectory_picture,
    )

    written = []
    poses = result.trace.poses if result.trace is not None else np.zeros((0, 4))
    trajectory = poses[:, 1:3]
    title = run_title(data)
    written.append(
        save_trajectory_picture(
            result.grid, trajectory, out / "trajectory.png", truth=world, title=title
        )
    )
    snap = result.snapshot or {}
    cost = snap.get("figure_cost", snap.get("cost"))
    if cost is not None:
        when = snap.get("figure_t_s")
        label = f"cost matrix at {when / 60:.1f} min" if when is not None else "cost matrix"
        written.append(
            save_cost_matrix_picture(
                cost,
                result.grid.frame,
                out / "cost_matrix.png",
                goal=snap.get("figure_goal", snap.get("goal")),
                trajectory_xy=trajectory,
                title=f"{label} ({int(np.isfinite(cost).sum())} cells); {title}",
            )
        )
    if graph is not None:
        written.append(_graph_picture(result, graph, out / "graph.png", world))
    return written


def _graph_picture(result: EpisodeResult, graph: Any, path: Path, world: Any) -> Path:
    """The final graph over the learned map, by the topology helper's plot module."""
    from toponav.plot import graph as graph_plot  # noqa: PLC0415 - another helper's module

    for name in ("save_graph_over_grid", "save_graph_picture", "save_graph_figure"):
        fn = getattr(graph_plot, name, None)
        if fn is not None:
            return fn(graph, result.grid, path, truth=world) or path
    msg = "toponav.plot.graph has no save_graph_picture function"
    raise AttributeError(msg)

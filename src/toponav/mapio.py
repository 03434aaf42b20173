"""Export and import of the learned grid: ROS map files and ``nav_msgs/OccupancyGrid`` JSON.

Both forms are *trinary* by default, the convention of ROS ``map_saver``:

========== ================ ===================== ======================
grid class ROS value (data) PGM gray level        map_server reads back
========== ================ ===================== ======================
free       0                254                   p = 1/255 < 0.196
occupied   100              0                     p = 1 > 0.65
unknown    -1               205                   0.196 <= p = 50/255
========== ================ ===================== ======================

ROS map (:func:`save_ros_map`): a YAML file (``image``, ``mode: trinary``, ``resolution``,
``origin: [x, y, 0]``, ``negate: 0``, ``occupied_thresh: 0.65``, ``free_thresh: 0.196``) and a
binary PGM (P5) whose top row is the top of the map. map_server's rule
(``p = (255 - gray) / 255``; occupied if ``p > occupied_thresh``, free if ``p < free_thresh``)
as implemented by :func:`toponav.world.ros_map.load_ros_map` gives back exactly the grid's
free / occupied / unknown masks; :func:`load_ros_grid` turns them into an
:class:`~toponav.mapping.OccupancyGrid`.

JSON (:func:`grid_to_message`, :func:`save_grid_json`, :func:`load_grid_json`): the fields of
``nav_msgs/OccupancyGrid``: ``header`` (``frame_id``), ``info`` (``resolution``, ``width``,
``height``, ``origin`` {``position`` {x, y, z}, ``orientation`` {x, y, z, w}}) and ``data``,
row-major starting at the LOWER-LEFT cell (so the image rows are flipped), values ``0..100``
or ``-1``. With ``graded=True`` known cells carry their occupancy in percent, clipped so that
the thresholds stored under the extra key ``toponav`` classify them exactly as the grid did.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from toponav.errors import MapFormatError
from toponav.frame import GridFrame
from toponav.mapping import InverseSonarModel, OccupancyGrid
from toponav.robot import RobotSpec

FREE_GRAY = 254
OCCUPIED_GRAY = 0
UNKNOWN_GRAY = 205
ROS_OCCUPIED_THRESH = 0.65
ROS_FREE_THRESH = 0.196


def _trinary_values(grid: OccupancyGrid) -> NDArray[np.int8]:
    values = np.full(grid.shape, -1, dtype=np.int8)
    values[grid.free_mask()] = 0
    values[grid.occupied_mask()] = 100
    return values


def save_ros_map(
    grid: OccupancyGrid, yaml_path: str | Path, *, image_name: str | None = None
) -> Path:
    """Write ``grid`` as a ROS map: ``yaml_path`` plus a trinary PGM beside it.

    Parameters
    ----------
    grid : OccupancyGrid
        The learned grid.
    yaml_path : str or Path
        Where the YAML goes; its folder is created.
    image_name : str, optional
        File name of the PGM (default: the YAML's stem + ``.pgm``).

    Returns
    -------
    Path
        The YAML path.
    """
    yaml_path = Path(yaml_path)
    yaml_path.parent.mkdir(parents=True, exist_ok=True)
    image_name = image_name or f"{yaml_path.stem}.pgm"
    gray = np.full(grid.shape, UNKNOWN_GRAY, dtype=np.uint8)
    gray[grid.free_mask()] = FREE_GRAY
    gray[grid.occupied_mask()] = OCCUPIED_GRAY
    rows, cols = grid.shape
    header = f"P5\n# CREATOR: toponav {grid.frame.resolution_m:.6g} m/pix\n{cols} {rows}\n255\n"
    (yaml_path.parent / image_name).write_bytes(header.encode("ascii") + gray.tobytes())
    ox, oy = grid.frame.origin_xy_m
    # written by hand in map_saver's layout (flow-style origin); floats as repr round-trip
    plain = re.fullmatch(r"[A-Za-z0-9_.\-]+", image_name) is not None
    text = (
        f"image: {image_name if plain else json.dumps(image_name)}\n"
        "mode: trinary\n"
        f"resolution: {float(grid.frame.resolution_m)!r}\n"
        f"origin: [{float(ox)!r}, {float(oy)!r}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {ROS_OCCUPIED_THRESH}\n"
        f"free_thresh: {ROS_FREE_THRESH}\n"
    )
    yaml_path.write_text(text, encoding="utf-8")
    return yaml_path


def load_ros_grid(
    yaml_path: str | Path, robot: RobotSpec | str, model: InverseSonarModel | None = None
) -> OccupancyGrid:
    """Read a ROS map (any map_server map) into a grid certain of its free / occupied cells.

    Uses :func:`toponav.world.ros_map.load_ros_map`, so any thresholds and modes it accepts
    work; the in-between cells become unknown (log-odds 0).
    """
    from toponav.world.ros_map import load_ros_map  # noqa: PLC0415 - the world loader is optional here

    ros = load_ros_map(yaml_path)
    return OccupancyGrid.from_masks(
        ros.frame, robot, free=np.asarray(ros.free), occupied=np.asarray(ros.occupied), model=model
    )


def _percent_bounds(model: InverseSonarModel) -> tuple[float, float, int, int]:
    p_free = 1.0 / (1.0 + math.exp(-model.free_threshold))
    p_occ = 1.0 / (1.0 + math.exp(-model.occupied_threshold))
    # the exact comparisons the reader makes, so that no rounding can move a cell across
    free_max = max(v for v in range(101) if v / 100.0 < p_free)
    occ_min = min(v for v in range(101) if v / 100.0 > p_occ)
    return p_free, p_occ, free_max, occ_min


def grid_to_message(grid: OccupancyGrid, *, frame_id: str = "map", graded: bool = False) -> dict:
    """The grid as a ``nav_msgs/OccupancyGrid`` dictionary (JSON-ready).

    Parameters
    ----------
    grid : OccupancyGrid
        The learned grid.
    frame_id : str
        ``header.frame_id``.
    graded : bool
        Write known cells as their occupancy in percent instead of 0 / 100.

    Returns
    -------
    dict
        ``header``, ``info``, ``data`` (row-major from the lower-left cell) and ``toponav``
        (the free / occupied thresholds in probability, for exact reading back).
    """
    p_free, p_occ, free_max, occ_min = _percent_bounds(grid.model)
    if graded:
        percent = np.rint(100.0 * grid.probability()).astype(np.int16)
        values = np.full(grid.shape, -1, dtype=np.int16)
        free = grid.free_mask()
        occupied = grid.occupied_mask()
        values[free] = np.minimum(percent[free], free_max)
        values[occupied] = np.maximum(percent[occupied], occ_min)
    else:
        values = _trinary_values(grid).astype(np.int16)
    rows, cols = grid.shape
    ox, oy = grid.frame.origin_xy_m
    return {
        "header": {"frame_id": frame_id, "stamp": {"sec": 0, "nanosec": 0}},
        "info": {
            "resolution": float(grid.frame.resolution_m),
            "width": int(cols),
            "height": int(rows),
            "origin": {
                "position": {"x": float(ox), "y": float(oy), "z": 0.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            },
        },
        "data": values[::-1].ravel().tolist(),
        "toponav": {"free_thresh": p_free, "occupied_thresh": p_occ},
    }


@dataclass(frozen=True, eq=False)
class GridMessage:
    """A ``nav_msgs/OccupancyGrid`` read back: frame, values in image row order, and masks.

    Attributes
    ----------
    frame : GridFrame
    values : ndarray of int8, shape frame.shape
        ROS values, row 0 at the top (the image order used everywhere else).
    free, occupied, unknown : ndarray of bool
    frame_id : str
    """

    frame: GridFrame
    values: NDArray[np.int8]
    free: NDArray[np.bool_]
    occupied: NDArray[np.bool_]
    unknown: NDArray[np.bool_]
    frame_id: str = "map"

    def to_grid(
        self, robot: RobotSpec | str, model: InverseSonarModel | None = None
    ) -> OccupancyGrid:
        """An occupancy grid certain of this message's free and occupied cells."""
        return OccupancyGrid.from_masks(
            self.frame, robot, free=self.free, occupied=self.occupied, model=model
        )


def _field(data: dict, key: str, source: str) -> object:
    if not isinstance(data, dict) or key not in data:
        raise MapFormatError(f"{source}: missing field {key!r}")
    return data[key]


def message_to_masks(message: dict, *, source: str = "message") -> GridMessage:
    """Parse a ``nav_msgs/OccupancyGrid`` dictionary (inverse of :func:`grid_to_message`).

    A value ``v`` in ``0..100`` is free when ``v / 100 < free_thresh`` and occupied when
    ``v / 100 > occupied_thresh``, with the thresholds of the ``toponav`` key if present, else
    ROS map_server's 0.196 / 0.65; ``-1`` is unknown.
    """
    info = _field(message, "info", source)
    try:
        resolution = float(_field(info, "resolution", source))
        width = int(_field(info, "width", source))
        height = int(_field(info, "height", source))
        position = _field(_field(info, "origin", source), "position", source)
        ox, oy = float(position["x"]), float(position["y"])
    except (TypeError, ValueError, KeyError) as exc:
        raise MapFormatError(f"{source}: malformed info ({exc})") from exc
    if width < 1 or height < 1 or not resolution > 0:
        raise MapFormatError(f"{source}: need width, height >= 1 and resolution > 0")
    data = _field(message, "data", source)
    try:
        flat = np.asarray(data, dtype=np.int64)
    except (TypeError, ValueError) as exc:
        raise MapFormatError(f"{source}: data must be integers ({exc})") from exc
    if flat.shape != (width * height,):
        raise MapFormatError(
            f"{source}: data holds {flat.size} values, width * height = {width * height}"
        )
    if np.any((flat < -1) | (flat > 100)):
        raise MapFormatError(f"{source}: data values must be -1 or in 0..100")
    thresholds = message.get("toponav", {}) or {}
    free_thresh = float(thresholds.get("free_thresh", ROS_FREE_THRESH))
    occ_thresh = float(thresholds.get("occupied_thresh", ROS_OCCUPIED_THRESH))
    values = flat.reshape(height, width)[::-1].astype(np.int8)  # lower-left first -> image rows
    known = values >= 0
    free = known & (values / 100.0 < free_thresh)
    occupied = known & (values / 100.0 > occ_thresh)
    frame_id = str(message.get("header", {}).get("frame_id", "map"))
    return GridMessage(
        frame=GridFrame((height, width), resolution, (ox, oy)),
        values=np.ascontiguousarray(values),
        free=free,
        occupied=occupied,
        unknown=~(free | occupied),
        frame_id=frame_id,
    )


def save_grid_json(
    grid: OccupancyGrid, path: str | Path, *, frame_id: str = "map", graded: bool = False
) -> Path:
    """Write :func:`grid_to_message` as JSON to ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    message = grid_to_message(grid, frame_id=frame_id, graded=graded)
    path.write_text(json.dumps(message, separators=(",", ":")), encoding="utf-8")
    return path


def load_grid_json(path: str | Path) -> GridMessage:
    """Read a ``nav_msgs/OccupancyGrid`` JSON file (see :func:`message_to_masks`)."""
    path = Path(path)
    if not path.is_file():
        raise MapFormatError(f"{path}: grid JSON file not found")
    try:
        message = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MapFormatError(f"{path}: not valid JSON ({exc})") from exc
    return message_to_masks(message, source=str(path))

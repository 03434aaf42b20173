"""The occupancy grid the robot learns from its sonar ring (Szabo, section 2.1).

Sensor interpretation, integration over time and the global grid of the paper: every scan
adds the log-odds of the inverse sonar model (:mod:`toponav.inverse_sonar`) to each cell of
each cone, which is Bayes' rule under the assumption that readings are independent given the
map (Thrun, Burgard & Fox, *Probabilistic Robotics*, Table 9.1). The prior is 0 (p = 0.5). A
cell is *free* below ``free_threshold``, *occupied* above ``occupied_threshold``, *unknown* in
between; the free and occupied counts are kept up to date by the kernel, so
:meth:`OccupancyGrid.known_count` costs nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from toponav.errors import InvalidParameterError, OutOfMapError
from toponav.frame import GridFrame
from toponav.inverse_sonar import (
    STATUS_BAD_RANGE,
    STATUS_POSE_OUTSIDE,
    InverseSonarModel,
    grid_summary,
    kernel_buffer,
    log_odds_of,
    scan_kernel,
)
from toponav.robot import RobotSpec, load_robot
from toponav.types import Pose

__all__ = ["InverseSonarModel", "OccupancyGrid"]


class OccupancyGrid:
    """A log-odds occupancy grid on the world's frame, updated from the sonar ring.

    Parameters
    ----------
    frame : GridFrame
        Resolution, origin and shape (use the world's frame).
    robot : RobotSpec or str
        The robot whose sonars feed the grid (a profile name is loaded).
    model : InverseSonarModel
        Inverse sensor model and classification thresholds.

    Examples
    --------
    >>> from toponav.frame import GridFrame
    >>> from toponav.types import Pose
    >>> grid = OccupancyGrid(GridFrame((100, 100), 0.01), "khepera")
    >>> grid.update(Pose(0.5, 0.5, 0.0), [0.15] * 24)
    >>> bool(grid.free_mask()[50, 50]), grid.occupied_count()
    (True, 0)
    """

    def __init__(
        self,
        frame: GridFrame,
        robot: RobotSpec | str,
        model: InverseSonarModel | None = None,
    ) -> None:
        if not isinstance(frame, GridFrame):
            raise InvalidParameterError(f"frame must be a GridFrame, got {type(frame).__name__}")
        if isinstance(robot, str):
            robot = load_robot(robot)
        if not isinstance(robot, RobotSpec):
            raise InvalidParameterError(f"robot must be a RobotSpec, got {type(robot).__name__}")
        model = InverseSonarModel() if model is None else model
        if not isinstance(model, InverseSonarModel):
            raise InvalidParameterError(
                f"model must be an InverseSonarModel, got {type(model).__name__}"
            )
        self._frame = frame
        self._robot = robot
        self._model = model
        # the kernel's parameters, notes and the grid in one array; _lo views the grid
        self._buffer = kernel_buffer(frame, robot, model)
        self._lo = log_odds_of(self._buffer)
        # free and occupied counts, then the bit planes the kernel keeps in step with _lo
        self._summary = grid_summary(self._buffer)
        self._n_sonars = robot.sonar.count
        self._ranges_shape = (robot.sonar.count,)
        self.scans = 0

    # -- construction helpers -------------------------------------------------------------
    @classmethod
    def from_log_odds(
        cls,
        frame: GridFrame,
        robot: RobotSpec | str,
        log_odds: ArrayLike,
        model: InverseSonarModel | None = None,
    ) -> OccupancyGrid:
        """A grid holding a copy of ``log_odds`` (clamped to the model's limits)."""
        grid = cls(frame, robot, model)
        values = np.asarray(log_odds, dtype=np.float64)
        if values.shape != frame.shape:
            raise InvalidParameterError(
                f"log_odds shape {values.shape} does not match frame shape {frame.shape}"
            )
        if not np.all(np.isfinite(values)):
            raise InvalidParameterError("log_odds must be finite everywhere")
        grid._lo[...] = np.clip(values, grid.model.log_odds_min, grid.model.log_odds_max)
        grid._recount()
        return grid

    @classmethod
    def from_masks(
        cls,
        frame: GridFrame,
        robot: RobotSpec | str,
        *,
        free: ArrayLike,
        occupied: ArrayLike,
        model: InverseSonarModel | None = None,
    ) -> OccupancyGrid:
        """A grid that is certain about ``free`` and ``occupied`` cells, unknown elsewhere.

        Free cells get ``log_odds_min``, occupied cells ``log_odds_max``; the masks must not
        overlap.
        """
        free_b = np.asarray(free, dtype=bool)
        occ_b = np.asarray(occupied, dtype=bool)
        for name, mask in (("free", free_b), ("occupied", occ_b)):
            if mask.shape != frame.shape:
                raise InvalidParameterError(
                    f"{name} mask shape {mask.shape} does not match frame shape {frame.shape}"
                )
        overlap = int(np.count_nonzero(free_b & occ_b))
        if overlap:
            raise InvalidParameterError(f"free and occupied masks overlap in {overlap} cells")
        m = InverseSonarModel() if model is None else model
        values = np.zeros(frame.shape)
        values[free_b] = m.log_odds_min
        values[occ_b] = m.log_odds_max
        return cls.from_log_odds(frame, robot, values, m)

    @classmethod
    def from_probability(
        cls,
        frame: GridFrame,
        robot: RobotSpec | str,
        probability: ArrayLike,
        model: InverseSonarModel | None = None,
    ) -> OccupancyGrid:
        """A grid whose cells have the given occupancy probabilities (clamped log-odds)."""
        p = np.asarray(probability, dtype=np.float64)
        if p.shape != frame.shape:
            raise InvalidParameterError(
                f"probability shape {p.shape} does not match frame shape {frame.shape}"
            )
        if not np.all((p >= 0.0) & (p <= 1.0)):
            raise InvalidParameterError("probability must lie in [0, 1] everywhere")
        with np.errstate(divide="ignore"):
            values = np.log(p) - np.log1p(-p)
        m = InverseSonarModel() if model is None else model
        values = np.clip(values, m.log_odds_min, m.log_odds_max)
        return cls.from_log_odds(frame, robot, values, m)

    def copy(self) -> OccupancyGrid:
        """An independent copy (same frame, robot, model, values and scan count)."""
        other = OccupancyGrid(self._frame, self._robot, self._model)
        other._lo[...] = self._lo
        other._summary[...] = self._summary
        other.scans = self.scans
        return other

    def __getstate__(self) -> dict[str, object]:
        # _lo views the grid inside _buffer: pickle the buffer once, view it again on load
        state = self.__dict__.copy()
        del state["_lo"]
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._lo = log_odds_of(self._buffer)

    # -- the update -----------------------------------------------------------------------
    def update(self, pose: Pose, ranges_m: ArrayLike) -> None:
        """Integrate one sonar scan taken at ``pose`` (Bayes rule in log-odds).

        Parameters
        ----------
        pose : Pose
            True pose of the robot centre when the scan was taken.
        ranges_m : array_like of float, shape (n_sonars,)
            Echo distance per sonar from the body edge; ``>= range_m`` means no echo.

        Raises
        ------
        InvalidParameterError
            When ``ranges_m`` has the wrong length or holds negative / non-finite values.
        OutOfMapError
            When the robot centre lies outside the map.
        """
        # The common case (the simulator's float64 vector, float pose fields) goes to the
        # kernel as it is; the kernel takes ints and numpy scalars as float64 itself, and
        # refuses anything else (a list, another dtype, not a vector) with a TypeError.
        try:
            status = scan_kernel(
                self._buffer, self._summary, ranges_m, pose.x_m, pose.y_m, pose.theta_rad
            )
            ranges = ranges_m
        except TypeError:  # ranges to convert, or pose fields only float() takes
            ranges = np.asarray(ranges_m, dtype=np.float64)
            self._require_ranges_shape(ranges)
            x_m, y_m, theta_rad = float(pose.x_m), float(pose.y_m), float(pose.theta_rad)
            status = scan_kernel(self._buffer, self._summary, ranges, x_m, y_m, theta_rad)
        if status:  # (the kernel also checks the length: one range per sonar)
            self._raise_for(status, pose, ranges)
        self.scans += 1

    def _require_ranges_shape(self, ranges: NDArray[np.float64]) -> None:
        if ranges.shape != self._ranges_shape:
            raise InvalidParameterError(
                f"ranges_m must have shape ({self._n_sonars},), got {ranges.shape}"
            )

    def _raise_for(self, status: int, pose: Pose, ranges: NDArray[np.float64]) -> None:
        self._require_ranges_shape(ranges)
        if status == STATUS_BAD_RANGE:
            raise InvalidParameterError(
                f"ranges_m must be finite and >= 0, got {np.array2string(ranges, precision=4)}"
            )
        if status == STATUS_POSE_OUTSIDE:
            self._frame.require_point(pose.x_m, pose.y_m, name="pose")
            raise OutOfMapError(f"pose ({pose.x_m}, {pose.y_m}) is outside the map")

    # -- reading --------------------------------------------------------------------------
    @property
    def frame(self) -> GridFrame:
        """The grid's geometry."""
        return self._frame

    @property
    def robot(self) -> RobotSpec:
        """The robot whose sonars feed the grid."""
        return self._robot

    @property
    def model(self) -> InverseSonarModel:
        """The inverse sensor model and thresholds."""
        return self._model

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return self._frame.shape

    @property
    def log_odds(self) -> NDArray[np.float64]:
        """Log-odds of occupancy per cell, shape (rows, cols); a read-only view."""
        view = self._lo.view()
        view.setflags(write=False)
        return view

    def probability(self) -> NDArray[np.float64]:
        """Occupancy probability per cell, ``1 / (1 + exp(-log_odds))``."""
        return 1.0 / (1.0 + np.exp(-self._lo))

    def free_mask(self) -> NDArray[np.bool_]:
        """Cells classified free (log-odds below ``free_threshold``)."""
        return self._lo < self._model.free_threshold

    def occupied_mask(self) -> NDArray[np.bool_]:
        """Cells classified occupied (log-odds above ``occupied_threshold``)."""
        return self._lo > self._model.occupied_threshold

    def unknown_mask(self) -> NDArray[np.bool_]:
        """Cells classified neither free nor occupied."""
        return ~(self.free_mask() | self.occupied_mask())

    def free_count(self) -> int:
        """Number of free cells (kept up to date by the update; O(1))."""
        return self._summary.item(0)

    def occupied_count(self) -> int:
        """Number of occupied cells (O(1))."""
        return self._summary.item(1)

    def known_count(self) -> int:
        """Number of cells classified free or occupied (O(1))."""
        return self._summary.item(0) + self._summary.item(1)

    def _cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        self._frame.require_point(x_m, y_m, name="point")
        row, col = self._frame.world_to_cell(x_m, y_m)
        return int(row), int(col)

    def log_odds_at(self, x_m: float, y_m: float) -> float:
        """Log-odds of the cell holding world point ``(x_m, y_m)``; OutOfMapError outside."""
        row, col = self._cell_of(x_m, y_m)
        return float(self._lo[row, col])

    def probability_at(self, x_m: float, y_m: float) -> float:
        """Occupancy probability at world point ``(x_m, y_m)``; OutOfMapError outside."""
        return float(1.0 / (1.0 + math.exp(-self.log_odds_at(x_m, y_m))))

    def log_odds_at_cell(self, row: int, col: int) -> float:
        """Log-odds of cell ``(row, col)``; OutOfMapError outside."""
        self._frame.require_cell(row, col)
        return float(self._lo[row, col])

    def state_at(self, x_m: float, y_m: float) -> str:
        """``"free"``, ``"occupied"`` or ``"unknown"`` at world point ``(x_m, y_m)``."""
        value = self.log_odds_at(x_m, y_m)
        if value < self._model.free_threshold:
            return "free"
        if value > self._model.occupied_threshold:
            return "occupied"
        return "unknown"

    def _recount(self) -> None:
        self._summary[...] = grid_summary(self._buffer)

    def __repr__(self) -> str:
        return (
            f"OccupancyGrid(shape={self.shape}, resolution_m={self._frame.resolution_m}, "
            f"free={self.free_count()}, occupied={self.occupied_count()}, scans={self.scans})"
        )

"""The ground truth: an immutable occupancy raster with its frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from toponav.errors import InvalidParameterError
from toponav.frame import GridFrame


@dataclass(frozen=True, eq=False)
class World:
    """A ground-truth world: which cells are occupied, and where the raster sits.

    Parameters
    ----------
    name : str
        Arena name or map file stem.
    occupied : ndarray of bool, shape (rows, cols)
        True where an obstacle is. Cells that a map file calls unknown are occupied here:
        a robot must not drive into space nobody has mapped. A read-only copy is kept.
    frame : GridFrame
        Resolution and origin; ``frame.shape`` must equal ``occupied.shape``.
    description : str
        One line for listings.
    """

    name: str
    occupied: NDArray[np.bool_]
    frame: GridFrame
    description: str = ""
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        occupied = np.asarray(self.occupied)
        if occupied.ndim != 2:
            raise InvalidParameterError(f"occupied must be 2-D, got shape {occupied.shape}")
        if tuple(occupied.shape) != self.frame.shape:
            raise InvalidParameterError(
                f"occupied shape {occupied.shape} does not match frame shape {self.frame.shape}"
            )
        occupied = np.array(occupied, dtype=bool, copy=True)
        occupied.setflags(write=False)
        object.__setattr__(self, "occupied", occupied)

    @property
    def free(self) -> NDArray[np.bool_]:
        """True where the world is free."""
        return ~self.occupied

    @property
    def resolution_m(self) -> float:
        """Metres per cell."""
        return self.frame.resolution_m

    @property
    def free_area_m2(self) -> float:
        """Total free area in square metres."""
        return float(np.count_nonzero(~self.occupied)) * self.frame.cell_area_m2

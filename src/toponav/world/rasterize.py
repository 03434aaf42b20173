"""Vector shapes to a watertight occupancy raster.

A wall drawn from vector shapes must stay a wall after rasterisation: neither a sonar ray
traversed cell by cell nor the robot's body may slip through it. Two rules guarantee that:

1. every cell the centre line of a wall (or the outline of a polygon) passes through is
   occupied (the *supercover* of the segment, which is 4-connected), together with every
   cell whose centre lies within half the wall thickness of the centre line; and
2. after all shapes are drawn, every place where two occupied cells touch only at a corner
   (an 8-connected-only diagonal contact, the classic leak of digital lines) is closed by
   filling one of the two shared 4-neighbours (:func:`close_diagonal_gaps`).

After rule 2 the occupied cells have no 2x2 window of the form ``[[1, 0], [0, 1]]`` or
``[[0, 1], [1, 0]]``, so a ray moving between free cells never crosses a wall at a corner.

Filled shapes (polygons, circles) occupy the cells whose centre is inside. Polygons are
filled with the even-odd rule by scanlines through the cell centres.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

from toponav.errors import InvalidParameterError
from toponav.frame import GridFrame


@dataclass(frozen=True)
class Segment:
    """A straight wall from ``start`` to ``end`` (metres) of full ``thickness_m``."""

    start: tuple[float, float]
    end: tuple[float, float]
    thickness_m: float = 0.0
    carve: bool = False

    def __post_init__(self) -> None:
        _require_points((self.start, self.end), "segment")
        if not (math.isfinite(self.thickness_m) and self.thickness_m >= 0):
            raise InvalidParameterError(
                f"segment thickness_m must be finite and >= 0, got {self.thickness_m}"
            )


@dataclass(frozen=True)
class Polygon:
    """A filled polygon (vertices in metres, implicitly closed).

    Occupies the cells whose centre is inside plus every cell its outline passes through
    (so a polygon thinner than a cell does not vanish or break up).

    With ``carve=True`` the cells whose centres are inside become free instead (used to cut
    corridors out of solid rock); the outline is then not drawn.
    """

    points: tuple[tuple[float, float], ...]
    carve: bool = False

    def __post_init__(self) -> None:
        points = tuple((float(x), float(y)) for x, y in self.points)
        if len(points) < 3:
            raise InvalidParameterError(f"polygon needs >= 3 points, got {len(points)}")
        _require_points(points, "polygon")
        object.__setattr__(self, "points", points)


@dataclass(frozen=True)
class Circle:
    """A filled disc (a round obstacle) centred at ``center`` with ``radius_m``."""

    center: tuple[float, float]
    radius_m: float
    carve: bool = False

    def __post_init__(self) -> None:
        _require_points((self.center,), "circle")
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise InvalidParameterError(f"circle radius_m must be > 0, got {self.radius_m}")


Shape = Segment | Polygon | Circle


def _require_points(points: Iterable[Sequence[float]], what: str) -> None:
    for point in points:
        if len(point) != 2 or not all(math.isfinite(float(v)) for v in point):
            raise InvalidParameterError(f"{what} point must be two finite numbers, got {point}")


def rectangle(x0: float, y0: float, x1: float, y1: float, *, carve: bool = False) -> Polygon:
    """An axis-aligned filled rectangle between two corners (metres)."""
    return Polygon(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), carve=carve)


def _centres(frame: GridFrame) -> tuple[NDArray, NDArray]:
    """World x of every column centre and world y of every row centre."""
    ox, oy = frame.origin_xy_m
    res = frame.resolution_m
    xs = ox + (np.arange(frame.cols) + 0.5) * res
    ys = oy + (frame.rows - np.arange(frame.rows) - 0.5) * res
    return xs, ys


def _window(frame: GridFrame, xmin: float, ymin: float, xmax: float, ymax: float):
    """Row/column slices covering a world-space box (clipped to the raster), or None."""
    # GridFrame.world_to_image's formula on plain floats (the same IEEE operations).
    ox, oy = frame.origin_xy_m
    res = frame.resolution_m
    u0 = (float(xmin) - ox) / res
    u1 = (float(xmax) - ox) / res
    v0 = frame.rows - (float(ymax) - oy) / res
    v1 = frame.rows - (float(ymin) - oy) / res
    c0 = max(math.floor(u0) - 1, 0)
    c1 = min(math.floor(u1) + 2, frame.cols)
    r0 = max(math.floor(v0) - 1, 0)
    r1 = min(math.floor(v1) + 2, frame.rows)
    if c0 >= c1 or r0 >= r1:
        return None
    return slice(r0, r1), slice(c0, c1)


Patch = tuple[slice, slice, NDArray[np.bool_]]


def _segment_patch(frame: GridFrame, segment: Segment, *, open_cells: bool = False) -> Patch | None:
    """The cells of one wall as a window of the raster and its local mask.

    The supercover uses half-open cells (``[c, c + 1)`` in image coordinates, as
    :meth:`GridFrame.world_to_cell` does), so a wall lying exactly on a grid line claims one
    column, not both. With ``open_cells`` a cell counts only if the segment passes through
    its open interior (used for polygon outlines, so a rectangle on grid lines gains nothing).
    """
    (x0, y0), (x1, y1) = segment.start, segment.end
    half = segment.thickness_m / 2.0
    win = _window(
        frame, min(x0, x1) - half, min(y0, y1) - half, max(x0, x1) + half, max(y0, y1) + half
    )
    if win is None:
        return None
    rows, cols = win
    xs, ys = _centres(frame)
    local = np.empty((rows.stop - rows.start, cols.stop - cols.start), dtype=bool)
    _segment_kernel(
        xs[cols],
        ys[rows],
        tuple(map(float, (x0, y0, x1, y1, half, frame.resolution_m))),
        open_cells,
        local,
    )
    return rows, cols, local


@njit(cache=True)
def _segment_kernel(xs, ys, geometry, open_cells, out):
    """The cells of :func:`_segment_patch` whose centres are ``xs`` x ``ys`` (into ``out``).

    Near: the centre lies within ``half`` of the segment. Supercover: a cell square meets
    the segment iff the bounding boxes overlap and the segment's line separates (or
    touches) the square's corners (separating-axis test); the square is nudged by a 1e-7
    cell so ties on grid lines go one way only.
    """
    x0, y0, x1, y1, half, res = geometry
    dx = x1 - x0
    dy = y1 - y0
    length2 = dx * dx + dy * dy
    nudge = 1e-7 * res
    h = res / 2.0
    if open_cells:
        h -= nudge
    nx = -dy
    ny = dx
    reach = h * (abs(nx) + abs(ny))
    lo_x, hi_x = min(x0, x1), max(x0, x1)
    lo_y, hi_y = min(y0, y1), max(y0, y1)
    for r in range(ys.size):
        for c in range(xs.size):
            cx = xs[c]
            cy = ys[r]
            t = 0.0
            if length2 > 0:
                t = min(max(((cx - x0) * dx + (cy - y0) * dy) / length2, 0.0), 1.0)
            near = math.hypot(cx - (x0 + t * dx), cy - (y0 + t * dy)) <= half
            if not open_cells:
                cx = cx - nudge
                cy = cy + nudge
            box = cx + h >= lo_x and cx - h <= hi_x and cy + h >= lo_y and cy - h <= hi_y
            side = nx * (cx - x0) + ny * (cy - y0)
            out[r, c] = near or (box and abs(side) <= reach)


def _full(frame: GridFrame, patch: Patch | None) -> NDArray[np.bool_]:
    mask = np.zeros(frame.shape, dtype=bool)
    if patch is not None:
        rows, cols, local = patch
        mask[rows, cols] = local
    return mask


def segment_cells(frame: GridFrame, segment: Segment) -> NDArray[np.bool_]:
    """Cells of one wall segment: its supercover plus centres within half its thickness."""
    return _full(frame, _segment_patch(frame, segment))


def polygon_inside(frame: GridFrame, points: Sequence[tuple[float, float]]) -> NDArray[np.bool_]:
    """Cells whose centre lies inside the polygon (even-odd rule, scanline fill)."""
    pts = np.asarray(points, dtype=float)
    x0, y0 = pts[:, 0], pts[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    xs, ys = _centres(frame)
    mask = np.zeros(frame.shape, dtype=bool)
    _scanline_fill(np.ascontiguousarray(x0), np.ascontiguousarray(y0), x1, y1, xs, ys, mask)
    return mask


@njit(cache=True)
def _scanline_fill(x0, y0, x1, y1, xs, ys, mask):  # noqa: PLR0917
    """Even-odd scanline fill of the polygon with edges ``(x0, y0) -> (x1, y1)``.

    A cell centre ``(xs[c], ys[r])`` is inside when an odd number of the edges crossing
    scanline ``ys[r]`` cross it at ``x <= xs[c]``. That parity does not depend on the order
    of the crossings, so each crossing flips the columns from the first centre at or right
    of it (a binary search on the sorted ``xs``) and a running parity fills the row.
    """
    n_edges = x0.size
    flips = np.zeros(xs.size + 1, np.bool_)
    for row in range(ys.size):
        y = ys[row]
        crossed = False
        for e in range(n_edges):
            lo = min(y0[e], y1[e])
            hi = max(y0[e], y1[e])
            # Half-open rule [lo, hi) so a vertex on the scanline is counted once.
            if lo <= y < hi:
                x = x0[e] + (y - y0[e]) * (x1[e] - x0[e]) / (y1[e] - y0[e])
                j = np.searchsorted(xs, x)  # first centre with xs[j] >= x
                flips[j] = not flips[j]
                crossed = True
        if not crossed:
            continue
        parity = False
        for c in range(xs.size):
            parity ^= flips[c]
            flips[c] = False
            mask[row, c] = parity
        flips[xs.size] = False


def _circle_patch(frame: GridFrame, circle: Circle) -> Patch | None:
    (x, y), r = circle.center, circle.radius_m
    win = _window(frame, x - r, y - r, x + r, y + r)
    if win is None:
        return None
    rows, cols = win
    xs, ys = _centres(frame)
    local = np.hypot(xs[cols][None, :] - x, ys[rows][:, None] - y) <= r
    row, col = (int(v) for v in frame.world_to_cell(x, y))
    if rows.start <= row < rows.stop and cols.start <= col < cols.stop:
        local[row - rows.start, col - cols.start] = True
    return rows, cols, local


def circle_cells(frame: GridFrame, circle: Circle) -> NDArray[np.bool_]:
    """Cells whose centre lies in the disc, plus the cell holding the disc's centre."""
    return _full(frame, _circle_patch(frame, circle))


def _polygon_patch(frame: GridFrame, polygon: Polygon) -> Patch | None:
    pts = np.asarray(polygon.points)
    win = _window(frame, *pts.min(axis=0), *pts.max(axis=0))
    if win is None:
        return None
    rows, cols = win
    sub = GridFrame(
        (rows.stop - rows.start, cols.stop - cols.start),
        frame.resolution_m,
        tuple(float(v) for v in frame.image_to_world(cols.start, rows.stop)),
    )
    local = polygon_inside(sub, polygon.points)
    if not polygon.carve:
        edges = zip(polygon.points, polygon.points[1:] + polygon.points[:1], strict=True)
        for a, b in edges:
            patch = _segment_patch(sub, Segment(a, b), open_cells=True)
            if patch is not None:
                local[patch[0], patch[1]] |= patch[2]
    return rows, cols, local


def shape_cells(frame: GridFrame, shape: Shape) -> NDArray[np.bool_]:
    """The cells one shape covers (for a carving shape: the cells it frees)."""
    return _full(frame, _patch(frame, shape))


def _patch(frame: GridFrame, shape: Shape) -> Patch | None:
    if isinstance(shape, Segment):
        return _segment_patch(frame, shape)
    if isinstance(shape, Circle):
        return _circle_patch(frame, shape)
    if isinstance(shape, Polygon):
        return _polygon_patch(frame, shape)
    raise InvalidParameterError(f"unknown shape type {type(shape).__name__}")


def close_diagonal_gaps(occupied: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Close every corner-only contact between occupied cells.

    Wherever a 2x2 window holds two occupied cells on one diagonal and two free cells on the
    other, the upper free cell of the window is filled; repeated until no such window is
    left (filling only adds cells, so this terminates). Afterwards the occupied set is
    4-connected wherever it was 8-connected, so nothing can pass between two occupied cells.

    Parameters
    ----------
    occupied : ndarray of bool, shape (rows, cols)

    Returns
    -------
    ndarray of bool
        A new array; the input is not modified.
    """
    occ = np.array(occupied, dtype=bool, copy=True)
    if occ.ndim != 2:
        raise InvalidParameterError(f"occupied must be 2-D, got shape {occ.shape}")
    while occ.shape[0] > 1 and occ.shape[1] > 1:
        a, b = occ[:-1, :-1], occ[:-1, 1:]
        c, d = occ[1:, :-1], occ[1:, 1:]
        main = a & d & ~b & ~c
        anti = b & c & ~a & ~d
        if not (main.any() or anti.any()):
            break
        occ[:-1, 1:] |= main  # fill the upper-right cell of a "\" contact
        occ[:-1, :-1] |= anti  # fill the upper-left cell of a "/" contact
    return occ


def has_diagonal_gap(occupied: NDArray[np.bool_]) -> bool:
    """Whether any 2x2 window touches occupied cells only at a corner."""
    occ = np.asarray(occupied, dtype=bool)
    a, b = occ[:-1, :-1], occ[:-1, 1:]
    c, d = occ[1:, :-1], occ[1:, 1:]
    return bool(((a & d & ~b & ~c) | (b & c & ~a & ~d)).any())


def rasterize(
    frame: GridFrame,
    shapes: Iterable[Shape],
    *,
    boundary: Sequence[tuple[float, float]] | None = None,
    solid: bool = False,
) -> NDArray[np.bool_]:
    """Rasterise vector shapes into a watertight occupied mask.

    Parameters
    ----------
    frame : GridFrame
        Raster geometry (resolution, origin, shape).
    shapes : iterable of Segment, Polygon, Circle
        Drawn in order: a shape occupies its cells, a shape with ``carve=True`` frees them.
    boundary : sequence of (x, y), optional
        Outer boundary polygon in metres; every cell whose centre lies outside is occupied.
    solid : bool
        Start from an all-occupied raster (for worlds carved out of rock, like the radial
        maze) instead of an empty one.

    Returns
    -------
    ndarray of bool, shape frame.shape
        Occupied cells, with every diagonal gap closed (:func:`close_diagonal_gaps`).
    """
    occupied = np.full(frame.shape, solid, dtype=bool)
    for shape in shapes:
        patch = _patch(frame, shape)
        if patch is None:
            continue
        rows, cols, local = patch
        if shape.carve:
            occupied[rows, cols] &= ~local
        else:
            occupied[rows, cols] |= local
    if boundary is not None:
        # Centre-outside cells only: drawing the outline too would eat one more cell row
        # into the interior wherever the boundary runs along a grid line. The staircase
        # left on slanted boundaries is made watertight by the diagonal closing below.
        occupied |= ~polygon_inside(frame, Polygon(tuple(boundary)).points)
    return close_diagonal_gaps(occupied)

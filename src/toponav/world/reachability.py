"""Where a round robot body can be, and which free cells it can reach.

A disc of radius ``r`` centred at a cell centre *overlaps* an occupied cell when the distance
from the centre to the nearest point of that cell's square is below ``r``. The set of integer
cell offsets that satisfy this is the *footprint*; dilating the occupied raster with it gives
exactly the cell centres where the body would overlap something (the configuration-space
obstacle of Lozano-Perez's C-space, sampled at cell centres). Cells outside the raster count
as occupied, so the body never leaves the map.

Connectivity of configuration space is 4-connected on purpose: a diagonal step between two
configuration-free centres whose two shared 4-neighbours are both blocked would squeeze the
body between obstacles, so it is not counted as a passage.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage

from toponav.errors import InvalidParameterError, StartPoseError
from toponav.types import Pose
from toponav.world.core import World

_FOUR_CONNECTED = ndimage.generate_binary_structure(2, 1)


def body_footprint(body_radius_cells: float) -> NDArray[np.bool_]:
    """Cell offsets whose squares a disc centred at a cell centre overlaps.

    Parameters
    ----------
    body_radius_cells : float
        Disc radius in cells (``body_radius_m / resolution_m``), ``>= 0``.

    Returns
    -------
    ndarray of bool, shape (2k + 1, 2k + 1)
        ``True`` at offset ``(dr, dc)`` (centre at ``[k, k]``) when the square of that cell
        comes strictly closer than the radius to the disc centre. The centre cell itself is
        always included.
    """
    if not (math.isfinite(body_radius_cells) and body_radius_cells >= 0):
        raise InvalidParameterError(
            f"body_radius_cells must be finite and >= 0, got {body_radius_cells}"
        )
    k = math.ceil(body_radius_cells + 0.5)
    offsets = np.arange(-k, k + 1, dtype=float)
    gap = np.maximum(np.abs(offsets) - 0.5, 0.0)
    dist = np.hypot(gap[:, None], gap[None, :])
    footprint = dist < body_radius_cells
    footprint[k, k] = True
    return footprint


def configuration_free(occupied: NDArray[np.bool_], body_radius_cells: float) -> NDArray[np.bool_]:
    """Cells where the centre of a round body can sit without overlapping an occupied cell.

    Parameters
    ----------
    occupied : ndarray of bool, shape (rows, cols)
        The obstacle raster (unknown cells should already be occupied).
    body_radius_cells : float
        Body radius in cells.

    Returns
    -------
    ndarray of bool, shape (rows, cols)
        ``True`` where a disc centred at the cell centre overlaps no occupied cell and stays
        inside the raster (configuration space sampled at cell centres).
    """
    occupied = np.asarray(occupied, dtype=bool)
    if occupied.ndim != 2:
        raise InvalidParameterError(f"occupied must be 2-D, got shape {occupied.shape}")
    return configuration_free_radii(occupied, (body_radius_cells,))[0]


def configuration_free_radii(
    occupied: NDArray[np.bool_], radii_cells: tuple[float, ...]
) -> list[NDArray[np.bool_]]:
    """:func:`configuration_free` of one obstacle raster for several body radii.

    The footprint of :func:`body_footprint` is a disc, so each of its rows is one centred
    run of cells: a centre is free when, for every footprint row, the run of that row's
    half-width around it in the raster row it falls on is clear. The row-wise clear runs
    of every half-width (:func:`_row_clear_kernel`) are computed once for all radii; the
    fit is then one flat AND per footprint row (:func:`_footprint_fit_kernel`). The same
    cells as scipy's binary dilation by the footprint; 11-15x faster than the running-count
    :func:`dilate` for radii of a few cells, as fast at ten.
    Memory: one byte per cell and half-width (the widest footprint row).

    Parameters
    ----------
    occupied : ndarray of bool, shape (rows, cols)
        The obstacle raster (unknown cells should already be occupied).
    radii_cells : tuple of float
        Body radii in cells, each finite and >= 0.

    Returns
    -------
    list of ndarray of bool, shape (rows, cols)
        One configuration space per radius, in order.
    """
    rows = [_footprint_rows(float(radius)) for radius in radii_cells]
    widest = max((int(half.max()) for half, _k in rows), default=0)
    clear = _row_clear_kernel(np.ascontiguousarray(occupied, dtype=np.bool_), widest)
    return [_footprint_fit_kernel(clear, half, k) for half, k in rows]


@functools.lru_cache(maxsize=16)
def _footprint_rows(radius_cells: float) -> tuple[np.ndarray, int]:
    """Half-widths of the footprint's rows (``dr = -k..k``) and ``k``; read only, cached."""
    footprint = body_footprint(radius_cells)
    widths = footprint.sum(axis=1).astype(np.int64)
    rows = np.flatnonzero(widths)  # the outer rows of the footprint array may be empty
    k = int(rows[-1]) - footprint.shape[0] // 2
    half = (widths[rows] - 1) // 2
    half.setflags(write=False)
    return half, k


@njit(cache=True)
def _row_clear_kernel(blocked, widest):  # pragma: no cover
    """``clear[h, r, c]``: columns ``c - h .. c + h`` of row ``r`` lie inside and unblocked.

    For ``h = 0 .. widest``, each layer the one below narrowed by one column each way, over
    the raster as one flat run of cells (the columns within ``h`` of a row's ends are then
    cleared): long branch-free byte loops that vectorise, where a running distance to the
    nearest blocked cell carries a dependency from cell to cell (4x slower). Outside the
    raster counts as blocked (the body cannot leave the map).
    """
    rows, cols = blocked.shape
    n = rows * cols
    flat = blocked.ravel()
    clear = np.zeros((widest + 1, n), np.bool_)
    free = clear[0]
    for i in range(n):
        free[i] = not flat[i]
    for h in range(1, widest + 1):
        m = n - 2 * h
        if cols <= 2 * h or m <= 0:
            continue  # no column is h from both ends: the layer stays False
        # Slices with the offsets folded in: plain i-indexed loops that vectorise.
        inner = clear[h - 1, h:]
        left = free[:m]
        right = free[2 * h :]
        out = clear[h, h:]
        for i in range(m):
            out[i] = inner[i] & left[i] & right[i]
        layer = clear[h]
        for r in range(rows):  # within h of a row's ends, the run would leave the raster
            for c in range(h):
                layer[r * cols + c] = False
                layer[r * cols + cols - 1 - c] = False
    return clear.reshape((widest + 1, rows, cols))


@njit(cache=True)
def _footprint_fit_kernel(clear, half, k):  # pragma: no cover
    """Cells whose footprint (row ``dr`` spans ``c +- half[dr + k]``) meets no blocked cell.

    ``clear``: :func:`_row_clear_kernel` of the blocked raster, with at least
    ``max(half) + 1`` layers. Outside the raster counts as blocked. One flat loop per
    footprint row over all raster rows at once (branch-free, vectorised).
    """
    rows, cols = clear.shape[1], clear.shape[2]
    # Rows closer than k to the raster's edge stay False: the footprint reaches outside.
    out = np.zeros(rows * cols, np.bool_)
    m = (rows - 2 * k) * cols  # the cells of rows k .. rows - k - 1
    if m > 0:
        dst = out[k * cols : k * cols + m]
        # Footprint row j (dr = j - k) of raster row r is raster row r - k + j: a slice of
        # layer half[j] that starts j rows in.
        src = clear[half[0]].ravel()[:m]
        for i in range(m):
            dst[i] = src[i]
        for j in range(1, 2 * k + 1):
            src = clear[half[j]].ravel()[j * cols : j * cols + m]
            for i in range(m):
                dst[i] &= src[i]
    return out.reshape((rows, cols))


def dilate(mask: NDArray[np.bool_], footprint: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Binary dilation of ``mask`` by a body footprint (outside the raster counts as free).

    The same cells as ``scipy.ndimage.binary_dilation(mask, structure=footprint)`` for the
    centred, point-symmetric footprints of :func:`body_footprint`, whose rows are intervals:
    a cell is set when any cell of one of those row intervals around it is, which a running
    count along each row answers in one subtraction per footprint row.

    Parameters
    ----------
    mask : ndarray of bool, shape (rows, cols)
    footprint : ndarray of bool, shape (2k + 1, 2k + 1)
        Point-symmetric, every non-empty row one interval.

    Returns
    -------
    ndarray of bool, shape (rows, cols)
    """
    footprint = np.asarray(footprint, dtype=bool)
    k = footprint.shape[0] // 2
    spans = np.tile(np.array([1, 0], np.int64), (footprint.shape[0], 1))  # empty: a > b
    for i, line in enumerate(footprint):
        (cols,) = np.nonzero(line)
        if cols.size:
            spans[i] = cols[0] - k, cols[-1] - k
            if cols[-1] - cols[0] + 1 != cols.size:
                raise InvalidParameterError("footprint rows must be intervals")
    if footprint.shape != (2 * k + 1, 2 * k + 1) or not (footprint == footprint[::-1, ::-1]).all():
        raise InvalidParameterError("footprint must be square, odd and point-symmetric")
    mask = np.ascontiguousarray(mask, dtype=bool)
    out = np.empty_like(mask)
    _dilate_kernel(mask, spans, out)
    return out


@njit(cache=True)
def _dilate_kernel(mask, spans, out):
    """``out[r, c]``: any ``mask[r + i - k, c + a .. c + b]`` for row ``i``'s span ``(a, b)``."""
    rows, cols = mask.shape
    k = spans.shape[0] // 2
    counts = np.zeros((rows, cols + 1), np.int32)  # counts[r, c]: set cells of row r left of c
    for r in range(rows):
        for c in range(cols):
            counts[r, c + 1] = counts[r, c] + mask[r, c]
    for r in range(rows):
        for c in range(cols):
            hit = False
            for i in range(spans.shape[0]):
                rr = r + i - k
                if spans[i, 0] > spans[i, 1] or rr < 0 or rr >= rows:
                    continue
                lo = min(max(c + spans[i, 0], 0), cols)
                hi = min(max(c + spans[i, 1] + 1, 0), cols)
                if counts[rr, hi] > counts[rr, lo]:
                    hit = True
                    break
            out[r, c] = hit


def _radius_cells(world: World, body_radius_m: float) -> float:
    if not (math.isfinite(body_radius_m) and body_radius_m > 0):
        raise InvalidParameterError(f"body_radius_m must be finite and > 0, got {body_radius_m}")
    return body_radius_m / world.frame.resolution_m


def body_overlaps_occupied(world: World, x_m: float, y_m: float, body_radius_m: float) -> bool:
    """Whether a disc at world position ``(x_m, y_m)`` overlaps an occupied or outside cell.

    The exact disc/square test (closest point of each nearby cell to the centre), the same
    rule :func:`configuration_free` samples at cell centres.
    """
    radius = _radius_cells(world, body_radius_m)
    u, v = (float(a) for a in world.frame.world_to_image(x_m, y_m))
    rows, cols = world.frame.shape
    for r in range(math.floor(v - radius), math.floor(v + radius) + 1):
        for c in range(math.floor(u - radius), math.floor(u + radius) + 1):
            du = u - min(max(u, c), c + 1)
            dv = v - min(max(v, r), r + 1)
            if du * du + dv * dv >= radius * radius:
                continue
            if not (0 <= r < rows and 0 <= c < cols) or world.occupied[r, c]:
                return True
    return False


def _start_cell(
    world: World, start_xy: tuple[float, float], config: NDArray[np.bool_], body_radius_m: float
) -> tuple[int, int]:
    """The configuration-free cell standing for a continuous start position."""
    x, y = float(start_xy[0]), float(start_xy[1])
    world.frame.require_point(x, y, name="start")
    row, col = (int(a) for a in world.frame.world_to_cell(x, y))
    if config[row, col]:
        return row, col
    if body_overlaps_occupied(world, x, y, body_radius_m):
        raise StartPoseError(
            f"start ({x:.3f}, {y:.3f}) m puts the body (radius {body_radius_m} m) "
            f"on an occupied cell of world {world.name!r}"
        )
    # A valid continuous pose near a wall may sit in a cell whose centre is just blocked:
    # take the nearest configuration-free centre within two cells.
    best: tuple[float, int, int] | None = None
    for r in range(row - 2, row + 3):
        for c in range(col - 2, col + 3):
            if 0 <= r < config.shape[0] and 0 <= c < config.shape[1] and config[r, c]:
                d = (r - row) ** 2 + (c - col) ** 2
                if best is None or d < best[0]:
                    best = (d, r, c)
    if best is None:
        raise StartPoseError(
            f"start ({x:.3f}, {y:.3f}) m is valid but no configuration-free cell is near it"
        )
    return best[1], best[2]


def reachable_free_mask(
    world: World, start_xy: tuple[float, float], body_radius_m: float
) -> NDArray[np.bool_]:
    """Free cells the robot's body can touch when it starts at ``start_xy``.

    Flood fill (4-connected) of configuration space from the start cell, dilated back by the
    body footprint, and-ed with the free cells. This is the ground truth coverage is judged
    against (design.md section 6).

    Parameters
    ----------
    world : World
        The ground truth.
    start_xy : tuple of float
        Start position ``(x, y)`` in metres.
    body_radius_m : float
        Body radius in metres.

    Returns
    -------
    ndarray of bool, shape world.frame.shape

    Raises
    ------
    StartPoseError
        If the body at the start overlaps an occupied cell.
    """
    radius = _radius_cells(world, body_radius_m)
    config = configuration_free(world.occupied, radius)
    row, col = _start_cell(world, start_xy, config, body_radius_m)
    labels, _ = ndimage.label(config, structure=_FOUR_CONNECTED)
    component = labels == labels[row, col]
    touched = dilate(component, body_footprint(radius))
    return touched & world.free


def largest_configuration_component(world: World, body_radius_m: float) -> NDArray[np.bool_]:
    """The largest 4-connected component of configuration space (cell centres)."""
    config = configuration_free(world.occupied, _radius_cells(world, body_radius_m))
    labels, count = ndimage.label(config, structure=_FOUR_CONNECTED)
    if count == 0:
        raise StartPoseError(
            f"world {world.name!r} has no place for a body of radius {body_radius_m} m"
        )
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def sample_start_pose(
    world: World, body_radius_m: float, rng: np.random.Generator | int | None
) -> Pose:
    """A random valid start pose, uniform over the largest configuration-space component.

    A cell of the component is drawn uniformly, then a position uniformly inside that cell
    (redrawn if the exact disc test fails, falling back to the cell centre, which is valid
    by construction), and a heading uniform in ``[-pi, pi)``.

    Parameters
    ----------
    world : World
        The ground truth.
    body_radius_m : float
        Body radius in metres.
    rng : numpy.random.Generator or int or None
        Source of randomness; an int seeds a new generator (same seed, same pose).

    Returns
    -------
    Pose
    """
    rng = np.random.default_rng(rng)
    component = largest_configuration_component(world, body_radius_m)
    rows, cols = np.nonzero(component)
    index = int(rng.integers(rows.size))
    r, c = int(rows[index]), int(cols[index])
    theta = float(rng.uniform(-math.pi, math.pi))
    for _ in range(8):
        du, dv = rng.uniform(0.0, 1.0, size=2)
        x, y = (float(a) for a in world.frame.image_to_world(c + du, r + dv))
        if not body_overlaps_occupied(world, x, y, body_radius_m):
            return Pose(x, y, theta)
    x, y = (float(a) for a in world.frame.cell_to_world(r, c))
    return Pose(x, y, theta)


def validate_start(world: World, pose: Pose, body_radius_m: float) -> None:
    """Raise :class:`StartPoseError` unless the body at ``pose`` is inside and touches nothing.

    Parameters
    ----------
    world : World
        The ground truth.
    pose : Pose
        Candidate start pose.
    body_radius_m : float
        Body radius in metres.
    """
    values = (pose.x_m, pose.y_m, pose.theta_rad)
    if not all(math.isfinite(v) for v in values):
        raise StartPoseError(f"start pose must be finite, got {values}")
    if not bool(world.frame.contains_point(pose.x_m, pose.y_m)):
        width, height = world.frame.size_m
        ox, oy = world.frame.origin_xy_m
        raise StartPoseError(
            f"start ({pose.x_m:.3f}, {pose.y_m:.3f}) m is outside world {world.name!r} "
            f"[{ox:.3f}, {ox + width:.3f}] x [{oy:.3f}, {oy + height:.3f}] m"
        )
    if body_overlaps_occupied(world, pose.x_m, pose.y_m, body_radius_m):
        raise StartPoseError(
            f"start ({pose.x_m:.3f}, {pose.y_m:.3f}) m puts the body (radius "
            f"{body_radius_m} m) on an occupied cell or over the edge of world {world.name!r}"
        )

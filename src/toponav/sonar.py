"""The sonar ring: 24 cones at the body edge, each sampled by a few exact ray casts.

Each sonar sits on the rim of the body at its mount angle and looks outwards; its cone of
``aperture_rad`` is sampled by ``rays_per_cone`` rays cast with the Amanatides & Woo traversal
of :mod:`toponav.raycast`, and the nearest echo wins (Szabo, section 2: 24 sonars of 15 cm).
Ranges are measured from the body edge.

**Webots incidence rule** (optional, ``SonarSpec.max_incidence_rad``; on at 22.5 degrees in the
``khepera`` profile, off in ``turtlebot``): a ray meeting a surface at more than that angle of
incidence is reflected away and gives no echo (max range for that ray). On a raster the cell
faces are all axis-aligned, so taken literally the rule would make a diagonal wall or a round
obstacle invisible except where it happens to face an axis. The surface normal is therefore
estimated from the world, not from the cell face: :func:`surface_normals` takes the gradient
of a Gaussian-smoothed occupancy raster at the free cell in front of the hit (``sigma_cells``;
``0`` falls back to the raw cell faces, the literal rule). Walls seen obliquely do go quiet,
as in Webots: with a 15 degree cone the rule leaves a wall visible only to the sonars within
about 30 degrees of its normal. Measured over random drives in the five arenas the rule drops
37-56 % of the echoes (those sonars read max range although a wall is in range, so a mapper
must not clear through max-range readings blindly), yet every scan kept at least one echo:
the nearest-echo cone usually has a ray that meets the wall head-on.

**Noise**: Gaussian, standard deviation ``noise_std_m``, added to echoes only (a max-range
"no echo" reading stays exactly ``range_m``, so a mapper can tell it from an echo), then
clipped to ``[0, range_m]``. Noise is drawn by the caller from a seeded
:class:`numpy.random.Generator` and passed to the kernel, so equal seeds give equal bits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray
from scipy import ndimage

from toponav.errors import InvalidParameterError
from toponav.raycast import cast_ray_cell_kernel, pad_blocked
from toponav.robot import RobotSpec
from toponav.types import Pose
from toponav.world.core import World

__all__ = [
    "DEFAULT_NORMAL_SIGMA_CELLS",
    "FREE_BINS",
    "SonarRing",
    "cast_ring",
    "free_range_table",
    "ring_kernel",
    "ring_raster",
    "surface_normals",
]

#: Smoothing (cells) of the occupancy raster whose gradient gives the surface normals.
DEFAULT_NORMAL_SIGMA_CELLS = 1.5


def surface_normals(
    blocked: NDArray[np.bool_], *, sigma_cells: float = DEFAULT_NORMAL_SIGMA_CELLS
) -> NDArray[np.float32]:
    """Outward surface normals (image coordinates) estimated at every cell.

    The normal at a free cell next to an obstacle is minus the normalised gradient of the
    occupancy raster smoothed with a Gaussian of ``sigma_cells`` (outside the raster counts
    as occupied). Where the gradient vanishes (a one-cell gap, far from any wall) the normal
    is ``(0, 0)`` and the ray cast falls back to the face it hit.

    Parameters
    ----------
    blocked : ndarray of bool, shape (rows, cols)
        The obstacle raster.
    sigma_cells : float
        Gaussian smoothing in cells (> 0).

    Returns
    -------
    ndarray of float32, shape (2, rows, cols)
        ``[0]`` the ``u`` component, ``[1]`` the ``v`` component.
    """
    if not (math.isfinite(sigma_cells) and sigma_cells > 0):
        raise InvalidParameterError(f"sigma_cells must be > 0, got {sigma_cells}")
    pad = math.ceil(4 * sigma_cells) + 1
    padded = np.pad(np.asarray(blocked, dtype=np.float64), pad, constant_values=1.0)
    smooth = ndimage.gaussian_filter(padded, sigma_cells, mode="nearest")
    grad_v, grad_u = np.gradient(smooth)
    grad_u = grad_u[pad:-pad, pad:-pad]
    grad_v = grad_v[pad:-pad, pad:-pad]
    norm = np.hypot(grad_u, grad_v)
    ok = norm > 1e-6
    out = np.zeros((2, *grad_u.shape), dtype=np.float32)
    out[0][ok] = -grad_u[ok] / norm[ok]
    out[1][ok] = -grad_v[ok] / norm[ok]
    return out


@dataclass(frozen=True, eq=False)
class SonarRing:
    """Precomputed ring geometry of a robot, in the robot's frame (world handedness).

    Attributes
    ----------
    range_m, body_radius_m, noise_std_m : float
        From the robot profile.
    cos_max_incidence : float
        Cosine of the incidence limit; ``-2`` switches the rule off.
    geometry : ndarray of float64, shape (count, 1 + rays_per_cone, 2)
        ``[k, 0]`` unit vector of sonar ``k``'s mount angle, ``[k, 1 + j]`` unit vector of ray
        ``j`` of its cone (centre ray first), both relative to the heading (x forward, y left).
    """

    range_m: float
    body_radius_m: float
    noise_std_m: float
    cos_max_incidence: float
    geometry: NDArray[np.float64]

    @classmethod
    def from_robot(cls, robot: RobotSpec) -> SonarRing:
        """Ring geometry of ``robot``'s sonar spec."""
        spec = robot.sonar
        mounts = spec.angles_rad()
        offsets = spec.ray_offsets_rad()
        # Centre ray first, then outwards: the nearest echo found early bounds later casts.
        offsets = offsets[np.argsort(np.abs(offsets), kind="stable")]
        rays = mounts[:, None] + offsets[None, :]
        geometry = np.empty((spec.count, 1 + spec.rays_per_cone, 2))
        geometry[:, 0, 0] = np.cos(mounts)
        geometry[:, 0, 1] = np.sin(mounts)
        geometry[:, 1:, 0] = np.cos(rays)
        geometry[:, 1:, 1] = np.sin(rays)
        geometry.setflags(write=False)
        inc = spec.max_incidence_rad
        return cls(
            range_m=float(spec.range_m),
            body_radius_m=float(robot.body_radius_m),
            noise_std_m=float(spec.noise_std_m),
            cos_max_incidence=-2.0 if inc is None else math.cos(inc),
            geometry=geometry,
        )

    @property
    def count(self) -> int:
        """Number of sonars."""
        return int(self.geometry.shape[0])

    def ray_angles(self) -> NDArray[np.float64]:
        """World angle of each ray relative to the heading, shape ``(count, rays_per_cone)``.

        From the unit vectors (within an ulp or two of the angles they were made from).
        """
        return np.ascontiguousarray(np.arctan2(self.geometry[:, 1:, 1], self.geometry[:, 1:, 0]))

    @property
    def uses_incidence(self) -> bool:
        """Whether the Webots incidence rule is on."""
        return self.cos_max_incidence > -1.5


#: Extension (cells along the ray) of each strip test beyond the echo bound: covers the
#: rounding of the traversal's crossing times (~1e-13 cells) many times over.
_STRIP_EPS_T = 1e-7
#: Inflation (cells) of each strip's cross-axis extent, for the same reason, in the
#: 32.32 fixed point of :func:`_strip_skip` (about 1e-6 cells).
_FX_ONE = 4294967296.0
_STRIP_EPS_FX = 4400


def ring_raster(
    blocked: NDArray[np.bool_], range_cells: float
) -> tuple[NDArray[np.bool_], NDArray[np.uint8], int]:
    """The obstacle raster in the form :func:`ring_kernel` reads.

    Parameters
    ----------
    blocked : ndarray of bool, shape (rows, cols)
        The obstacle raster.
    range_cells : float
        Sonar range in cells.

    Returns
    -------
    padded : ndarray of bool, shape (rows + 2 pad, cols + 2 pad)
        ``blocked`` with a blocked border of ``pad`` cells (wider than the range, so the
        strip tests never read outside it).
    masks : ndarray of uint8, shape (2, rows + 2 pad, cols + 2 pad)
        ``[0][r, c]`` has bit ``i`` set when ``padded[r + i, c]`` is blocked, ``[1][r, c]``
        when ``padded[r, c + i]`` is (``i < 8``; beyond the border counts as blocked): one
        load answers "is any of these up to 3 cells across a ray blocked?".
    pad : int
        The border width.
    """
    pad = math.ceil(range_cells) + 3
    padded = pad_blocked(blocked, pad)
    cells = padded.astype(np.uint8)
    masks = np.zeros((2, *cells.shape), np.uint8)
    for i in range(8):
        down = np.ones_like(cells)
        down[: cells.shape[0] - i] = cells[i:]
        masks[0] |= down << i
        right = np.ones_like(cells)
        right[:, : cells.shape[1] - i] = cells[:, i:]
        masks[1] |= right << i
    return padded, masks, pad


@njit(cache=True)
def _strip_skip(mask, base, sa, sb, a0, b0, da, db, t_end):  # noqa: PLR0917
    """Conservative test of a ray against the cells along its major axis ``a``.

    The ray starts at ``(a0, b0)`` (major, minor coordinates of the unpadded raster; cell
    ``(a, b)`` has flat index ``base + a sa + b sb``) and runs to ``t_end``; ``|da| >= |db|``,
    so it covers at most three cells across (minor axis) in each cell along. Each such strip
    of cells (inflated by :data:`_STRIP_EPS_B`) is one ``mask`` look-up, with the minor
    coordinate in 32.32 fixed point (integer steps, no float-to-int conversion per strip;
    its truncation errors, < 30 units of 2**-32, are far inside the inflation), and nothing
    waits on a comparison per cell as in the exact traversal. Returns ``-1`` if no strip
    holds a blocked cell (the exact traversal, which only enters cells these strips cover,
    then meets nothing before ``t_end``), else a distance before which the ray enters only
    free cells (the entry into the first strip with a blocked cell, minus a margin), for
    :func:`toponav.raycast.cast_ray_cell_kernel`'s ``t_skip``.
    """
    slope = db / da
    ia = math.floor(a0)
    if da > 0.0:
        n = math.floor(a0 + t_end * da) - ia
        bnd = ia + 1.0
        sgn = 1
    else:
        n = ia - math.floor(a0 + t_end * da)
        bnd = float(ia)
        sgn = -1
    idx = base + ia * sa
    eb = _STRIP_EPS_FX
    b_prev = np.int64(b0 * _FX_ONE)
    if n > 0:
        b_next = np.int64((b0 + (bnd - a0) * slope) * _FX_ONE)
        step = np.int64(sgn * slope * _FX_ONE)
        for k in range(n):
            r0 = (min(b_prev, b_next) - eb) >> 32
            span = ((max(b_prev, b_next) + eb) >> 32) - r0
            if mask[idx + r0 * sb] & ((2 << span) - 1):
                return max((bnd + (k - 1) * sgn - a0) / da - 2.0 * _STRIP_EPS_T, 0.0)
            b_prev = b_next
            b_next += step
            idx += sgn * sa
    b_end = np.int64((b0 + t_end * db) * _FX_ONE)
    r0 = (min(b_prev, b_end) - eb) >> 32
    span = ((max(b_prev, b_end) + eb) >> 32) - r0
    if mask[idx + r0 * sb] & ((2 << span) - 1):
        return max((bnd + (n - 1) * sgn - a0) / da - 2.0 * _STRIP_EPS_T, 0.0)
    return -1.0


#: Direction bins of :func:`free_range_table` (a power of two: the kernel masks the index).
FREE_BINS = 64
#: The table's distance unit (cells): entries are floors of distances in eighths of a cell.
_FREE_UNIT = 0.125
#: Angular inflation (rad) of each direction interval: covers the rounding between a ray's
#: angle ``theta + mount + offset`` and its rotated unit vector (~1e-15 rad) many times over.
_FREE_EPS_RAD = 1e-6


def _offset_table(reach_cells: float) -> NDArray[np.float64]:
    """Rows ``(dv, du, first_bin, n_bins, dist)`` for every cell offset within ``reach``."""
    k = math.ceil(reach_cells) + 1
    width = 2.0 * math.pi / FREE_BINS
    rows = []
    for dv in range(-k, k + 1):
        for du in range(-k, k + 1):
            if du == 0 and dv == 0:
                continue
            # The offset cell's square minus the start cell's: a 2 x 2 square around (du, dv).
            dist = math.hypot(max(abs(du) - 1, 0), max(abs(dv) - 1, 0))
            if dist > reach_cells:
                continue
            centre = math.atan2(-dv, du)  # world angle of image offset (du, dv)
            rel = [
                math.remainder(math.atan2(-(dv + cv), du + cu) - centre, 2.0 * math.pi)
                for cu in (-1, 1)
                for cv in (-1, 1)
                if (du + cu, dv + cv) != (0, 0)
            ]
            lo = math.floor((centre + min(rel) - _FREE_EPS_RAD) / width)
            hi = math.floor((centre + max(rel) + _FREE_EPS_RAD) / width)
            rows.append((dv, du, lo, hi - lo + 1, dist))
    return np.array(rows, dtype=np.float64)


@njit(cache=True)
def _fill_free_range(padded1, offsets, cap, out):
    rows = padded1.shape[0] - 2
    cols = padded1.shape[1] - 2
    for r in range(padded1.shape[0]):
        for c in range(padded1.shape[1]):
            if not padded1[r, c]:
                continue
            inner = True  # a blocked cell with no free neighbour is never touched first
            for rr in range(max(r - 1, 0), min(r + 2, padded1.shape[0])):
                for cc in range(max(c - 1, 0), min(c + 2, padded1.shape[1])):
                    if not padded1[rr, cc]:
                        inner = False
            if inner:
                continue
            for i in range(offsets.shape[0]):
                row = r - 1 - int(offsets[i, 0])
                col = c - 1 - int(offsets[i, 1])
                if row < 0 or col < 0 or row >= rows or col >= cols or padded1[row + 1, col + 1]:
                    continue
                q = min(cap, max(0, math.floor((offsets[i, 4] - 1e-6) / _FREE_UNIT)))
                first = int(offsets[i, 2])
                base = (row * cols + col) * FREE_BINS
                for b in range(first, first + int(offsets[i, 3])):
                    j = base + (b & (FREE_BINS - 1))
                    out[j] = min(out[j], q)


def free_range_table(blocked: NDArray[np.bool_], range_cells: float) -> NDArray[np.uint8]:
    """Per cell and direction bin, a lower bound of the free distance along any ray.

    Entry ``[(r * cols + c) * FREE_BINS + b]`` bounds (in eighths of a cell, rounded down)
    the distance at which any ray starting anywhere in free cell ``(r, c)`` with a world
    angle in bin ``b`` (width ``2 pi / FREE_BINS``, inflated by :data:`_FREE_EPS_RAD`) first
    touches a blocked closed square (outside the raster counts as blocked). Blocked cells
    farther than ``range_cells + 1`` are ignored (the ring never looks that far). A blocked
    square is touched along a direction only if the direction lies in the angles of its
    square minus the start square, at no less than their distance: sign-exact for the 8
    neighbours (so a sensor beside a wall still gets a bound for rays leaving it).

    Parameters
    ----------
    blocked : ndarray of bool, shape (rows, cols)
    range_cells : float
        Sonar range in cells (at most 30: the entries are bytes).

    Returns
    -------
    ndarray of uint8, shape (rows * cols * FREE_BINS,)
    """
    reach = float(range_cells) + 1.0
    if reach * 8 > 254:
        raise InvalidParameterError(f"range_cells must be <= 30, got {range_cells}")
    cap = math.floor(reach / _FREE_UNIT)
    out = np.full(blocked.size * FREE_BINS, cap, np.uint8)
    _fill_free_range(pad_blocked(blocked), _offset_table(reach), cap, out)
    return out


@njit(cache=True)
def ring_kernel(  # noqa: PLR0917
    padded, masks, pad, normals, geometry, u_c, v_c, cos_th, sin_th, body_cells, range_cells,
    cos_max_inc, res_m, noise_m, out_m, theta, ray_angles, free_table,
):
    """Cast the whole ring from a robot centre ``(u_c, v_c)`` (image coords) into ``out_m``.

    ``padded``, ``masks``, ``pad`` come from :func:`ring_raster`; coordinates are those of the
    unpadded raster. ``normals`` is the :func:`surface_normals` field (any other shape uses the
    cell faces; ignored when the rule is off, ``cos_max_inc <= -1``). ``noise_m`` holds one
    pre-drawn noise value per sonar (metres, already scaled). Results are metres from the
    body edge.

    ``free_table`` is a :func:`free_range_table` of the raster (empty: not used), looked up
    with the ray's world angle ``theta + ray_angles[k, j]`` (within 1e-15 rad of its unit
    vector): a ray whose free distance there already reaches the bound needs nothing else,
    the others are traversed exactly from there on. Without a table, rays are checked strip
    by strip along their major axis (:func:`_strip_skip`):
    most rays meet nothing within the current bound and need no exact traversal; the others
    are traversed exactly, counting without the merge the crossings the strips showed free.
    Both give the exact traversal's result bit for bit.
    """
    range_m = range_cells * res_m
    stride = padded.shape[1]
    rows = padded.shape[0] - 2 * pad
    cols = stride - 2 * pad
    flat = padded.reshape(padded.shape[0] * stride)
    base = pad * stride + pad
    mask_v = masks[0].reshape(flat.shape[0])  # strips across u-major rays (along v)
    mask_u = masks[1].reshape(flat.shape[0])  # strips across v-major rays (along u)
    use_rule = cos_max_inc > -1.0
    use_field = use_rule and normals.shape[0] == 2 and normals.shape[1] == rows
    use_table = free_table.shape[0] == rows * cols * FREE_BINS
    bin_scale = FREE_BINS / (2.0 * math.pi)
    for k in range(geometry.shape[0]):
        # World heading (cos, sin) -> image direction (cos, -sin).
        mx = geometry[k, 0, 0] * cos_th - geometry[k, 0, 1] * sin_th
        my = geometry[k, 0, 0] * sin_th + geometry[k, 0, 1] * cos_th
        su = u_c + body_cells * mx
        sv = v_c - body_cells * my
        # The start cell is shared by the cone's rays: locate it once.
        col = math.floor(su)
        row = math.floor(sv)
        n_rays = geometry.shape[1]
        best = range_cells
        if row < 0 or col < 0 or row >= rows or col >= cols:
            best = 0.0  # sensor outside the raster (the body touches its edge): echo at 0
            n_rays = 1
            idx = 0
        else:
            idx = (row + pad) * stride + col + pad
            if flat[idx]:
                best = 0.0  # sensor on a blocked cell (the body touches a wall): echo at 0
                n_rays = 1
        frac_u = su - col
        frac_v = sv - row
        cell_bins = (row * cols + col) * FREE_BINS
        for j in range(1, n_rays):
            dx = geometry[k, j, 0] * cos_th - geometry[k, j, 1] * sin_th
            dy = geometry[k, j, 0] * sin_th + geometry[k, j, 1] * cos_th
            du = dx
            dv = -dy
            # Bounded by the best echo so far: a ray can only matter if it beats it.
            if use_table:
                # Free up to t_skip: past the bound the traversal would return `best`;
                # short of it the traversal counts its way to t_skip without the merge.
                b = math.floor((theta + ray_angles[k, j - 1]) * bin_scale) & (FREE_BINS - 1)
                t_skip = free_table[cell_bins + b] * _FREE_UNIT
                if t_skip >= best + 1e-6:
                    continue
            else:
                t_end = best + _STRIP_EPS_T
                if abs(du) >= abs(dv):
                    t_skip = _strip_skip(mask_v, base, 1, stride, su, sv, du, dv, t_end)
                else:
                    t_skip = _strip_skip(mask_u, base, stride, 1, sv, su, dv, du, t_end)
                if t_skip < 0.0:
                    continue  # nothing within the bound: the traversal would return `best`
            t, nu, nv = cast_ray_cell_kernel(
                flat, stride, idx, frac_u, frac_v, du, dv, best, t_skip
            )
            if t >= best:
                continue
            if use_rule and t > 0.0:
                if use_field:
                    # Normal at the free cell just in front of the hit face.
                    fu = math.floor(su + t * du + 0.5 * nu)
                    fv = math.floor(sv + t * dv + 0.5 * nv)
                    if 0 <= fu < cols and 0 <= fv < rows:
                        gu = normals[0, fv, fu]
                        gv = normals[1, fv, fu]
                        if gu != 0.0 or gv != 0.0:
                            nu = gu
                            nv = gv
                if -(du * nu + dv * nv) < cos_max_inc:
                    continue  # reflected away: no echo from this ray
            best = t
        if best < range_cells:
            r = best * res_m + noise_m[k]
            out_m[k] = min(max(r, 0.0), range_m)
        else:
            out_m[k] = range_m


def cast_ring(
    world: World,
    pose: Pose,
    robot: RobotSpec,
    *,
    rng: np.random.Generator | int | None = None,
    normals: NDArray[np.float32] | None = None,
    sigma_cells: float = DEFAULT_NORMAL_SIGMA_CELLS,
) -> NDArray[np.float64]:
    """One sonar scan of ``robot`` at ``pose`` in ``world`` (metres from the body edge).

    Parameters
    ----------
    world : World
        The ground truth; its occupied cells (and everything outside) reflect.
    pose : Pose
        Robot centre and heading.
    robot : RobotSpec
        Body radius and sonar spec.
    rng : numpy.random.Generator or int or None
        Noise source; ``None`` gives noise-free ranges, an int seeds a generator.
    normals : ndarray, optional
        A precomputed :func:`surface_normals` field (recomputed otherwise when the rule is on).
    sigma_cells : float
        Smoothing for the normals; ``0`` uses the raw cell faces.

    Returns
    -------
    ndarray of float64, shape (count,)
        Nearest echo per sonar in ``[0, range_m]``; ``range_m`` means no echo.
    """
    values = (pose.x_m, pose.y_m, pose.theta_rad)
    if not all(math.isfinite(v) for v in values):
        raise InvalidParameterError(f"pose must be finite, got {values}")
    ring = SonarRing.from_robot(robot)
    if normals is None:
        normals = (
            surface_normals(world.occupied, sigma_cells=sigma_cells)
            if ring.uses_incidence and sigma_cells > 0
            else np.zeros((1, 1, 1), np.float32)
        )
    if rng is None or ring.noise_std_m == 0:
        noise = np.zeros(ring.count)
    else:
        noise = np.random.default_rng(rng).standard_normal(ring.count) * ring.noise_std_m
    occ = np.ascontiguousarray(world.occupied)
    u, v = (float(a) for a in world.frame.world_to_image(pose.x_m, pose.y_m))
    res = world.frame.resolution_m
    out = np.empty(ring.count)
    padded, masks, pad = ring_raster(occ, ring.range_m / res)
    ring_kernel(
        padded, masks, pad, normals, ring.geometry, u, v,
        math.cos(pose.theta_rad), math.sin(pose.theta_rad),
        ring.body_radius_m / res, ring.range_m / res, ring.cos_max_incidence, res, noise, out,
        pose.theta_rad, ring.ray_angles(), np.zeros(0, np.uint8),
    )
    return out

"""Ray bounds: strip tests and the free-range table never claim more than the exact cast."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from toponav.ray_bounds import FREE_BINS, _strip_skip, free_range_table, range_tables, ring_raster
from toponav.raycast import cast_ray, cast_ray_cell_kernel, first_hit_distance
from toponav.sonar import surface_normals

worlds = st.integers(0, 2**32 - 1).map(lambda s: np.random.default_rng(s).random((40, 40)) < 0.08)


def _box(n=100, wall=2):
    occ = np.zeros((n, n), bool)
    occ[:wall] = occ[-wall:] = True
    occ[:, :wall] = occ[:, -wall:] = True
    return occ


# A world, a start and a direction, and which of them to snap to the edges (see _snapped).
SNAPPED_RAYS = {
    "occ": worlds,
    "u": st.floats(0.0, 39.999),
    "v": st.floats(0.0, 39.999),
    "angle": st.floats(-math.pi, math.pi),
    "snap": st.sampled_from(["none", "start", "angle", "both"]),
}


def _snapped(u: float, v: float, angle: float, snap: str) -> tuple[float, float, float]:
    """Move the start to a cell edge or vertex and/or the angle to a bin edge (which include
    the axes and diagonals): the cases where a bound is most easily off by one."""
    if snap in {"start", "both"}:
        u, v = math.floor(u * 2) / 2, math.floor(v * 2) / 2
    if snap in {"angle", "both"}:
        angle = round(angle / (2 * math.pi / FREE_BINS)) * (2 * math.pi / FREE_BINS)
    return u, v, angle


@settings(max_examples=400, deadline=None)
@given(
    occ=worlds,
    u=st.floats(0.0, 39.999),
    v=st.floats(0.0, 39.999),
    angle=st.floats(-math.pi, math.pi),
    t_end=st.floats(0.0, 20.0),
    grid_aligned=st.booleans(),
)
# A subnormal direction component from a cell edge (1 / d overflows: 0 * inf).
@example(np.random.default_rng(0).random((40, 40)) < 0.08, 0.0, 9.0, -5e-324, 5.0, False)
@example(np.random.default_rng(0).random((40, 40)) < 0.08, 0.0, 2.0, -5e-324, 3.0, False)
def test_strip_skip_never_changes_the_exact_traversal(occ, u, v, angle, t_end, grid_aligned):
    """A strip 'miss' means the exact cast meets nothing; a skip gives the same bits."""
    if grid_aligned:  # starts on cell edges and vertices, the rounding-sensitive cases
        u, v = math.floor(u * 2) / 2, math.floor(v * 2) / 2
    padded, masks, pad = ring_raster(occ, 20.0)
    col, row = math.floor(u), math.floor(v)
    if occ[row, col]:
        return
    du, dv = math.cos(angle), math.sin(angle)
    stride = padded.shape[1]
    flat = padded.reshape(-1)
    base = pad * stride + pad
    idx = base + row * stride + col
    if abs(du) >= abs(dv):
        skip = _strip_skip(masks[0].reshape(-1), base, 1, stride, u, v, du, dv, t_end + 1e-7)
    else:
        skip = _strip_skip(masks[1].reshape(-1), base, stride, 1, v, u, dv, du, t_end + 1e-7)
    exact = cast_ray_cell_kernel(flat, stride, idx, u - col, v - row, du, dv, t_end, 0.0)
    if skip < 0:
        assert exact == (t_end, 0.0, 0.0)
    else:
        assert skip <= t_end + 1e-12
        fast = cast_ray_cell_kernel(flat, stride, idx, u - col, v - row, du, dv, t_end, skip)
        assert fast == exact  # bit for bit, normal included


@settings(max_examples=400, deadline=None)
@given(**SNAPPED_RAYS)
def test_free_range_table_is_a_lower_bound_of_the_exact_cast(occ, u, v, angle, snap):
    """No ray from a cell within a direction bin meets a wall before the table says."""
    u, v, angle = _snapped(u, v, angle, snap)
    col, row = math.floor(u), math.floor(v)
    if occ[row, col]:
        return
    table = free_range_table(occ, 15.0)
    b = math.floor(angle * FREE_BINS / (2 * math.pi)) & (FREE_BINS - 1)
    bound = table[(row * 40 + col) * FREE_BINS + b] / 8
    exact = first_hit_distance(occ, u, v, math.cos(angle), -math.sin(angle), 40.0)
    assert bound <= exact
    assert bound <= 16.0


def test_free_range_table_is_useful_in_the_open():
    occ = _box(60)
    table = free_range_table(occ, 15.0).reshape(60, 60, FREE_BINS)
    assert (table[30, 30] == 16 * 8).all()  # free well beyond the range in every direction
    # Beside the left wall (free side at u = 2): rays leaving it are free, rays into it not.
    assert table[30, 2, 0] == 16 * 8
    assert table[30, 2, FREE_BINS // 2] == 0


@settings(max_examples=400, deadline=None)
@given(**SNAPPED_RAYS)
def test_echo_range_table_is_a_lower_bound_of_every_echo(occ, u, v, angle, snap):
    """No ray from a cell within a direction bin gets an echo (the ring's incidence rule)
    before the echo table says, and the table never claims less than the free table."""
    u, v, angle = _snapped(u, v, angle, snap)
    col, row = math.floor(u), math.floor(v)
    if occ[row, col]:
        return
    cos_max = math.cos(math.radians(22.5))
    normals = surface_normals(occ)
    free, echo = range_tables(occ, 15.0, normals, cos_max)
    assert (echo >= free).all()
    b = math.floor(angle * FREE_BINS / (2 * math.pi)) & (FREE_BINS - 1)
    bound = echo[(row * 40 + col) * FREE_BINS + b] / 8
    du, dv = math.cos(angle), -math.sin(angle)
    t, nu, nv = cast_ray(occ, u, v, du, dv, 40.0)
    if t >= 40.0:
        return
    if t > 0.0:  # the ring's rule: the normal at the free cell in front of the hit face
        fu, fv = math.floor(u + t * du + 0.5 * nu), math.floor(v + t * dv + 0.5 * nv)
        if 0 <= fu < 40 and 0 <= fv < 40 and (normals[0, fv, fu] or normals[1, fv, fu]):
            nu, nv = float(normals[0, fv, fu]), float(normals[1, fv, fu])
        if -(du * nu + dv * nv) < cos_max:
            return  # reflected away: no echo, nothing to bound
    assert bound <= t


def test_echo_range_table_skips_walls_seen_obliquely():
    occ = _box(60)
    normals = surface_normals(occ)
    free, echo = range_tables(occ, 15.0, normals, math.cos(math.radians(22.5)))
    free = free.reshape(60, 60, FREE_BINS)
    echo = echo.reshape(60, 60, FREE_BINS)
    # Beside the left wall: head-on (bin of angle pi) it echoes, along it (60 deg off) not.
    assert echo[30, 3, FREE_BINS // 2] == free[30, 3, FREE_BINS // 2] < 16
    oblique = FREE_BINS // 2 + FREE_BINS // 6
    assert free[30, 3, oblique] < echo[30, 3, oblique]
    assert range_tables(occ, 15.0)[1].size == 0  # no normals: no echo table

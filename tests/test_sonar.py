"""The sonar ring: analytic ranges, the incidence rule, noise, and agreement with raycast."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from toponav.errors import InvalidParameterError
from toponav.frame import GridFrame
from toponav.raycast import cast_ray_cell_kernel, first_hit_distance
from toponav.robot import load_robot
from toponav.sonar import (
    FREE_BINS,
    SonarRing,
    _strip_skip,
    cast_ring,
    free_range_table,
    ring_kernel,
    ring_raster,
    surface_normals,
)
from toponav.types import Pose
from toponav.world.core import World

RES = 0.01
KHEPERA = load_robot("khepera")


def _robot(*, noise=0.0, incidence=KHEPERA.sonar.max_incidence_rad, rays=5):
    sonar = dataclasses.replace(
        KHEPERA.sonar, noise_std_m=noise, max_incidence_rad=incidence, rays_per_cone=rays
    )
    return dataclasses.replace(KHEPERA, sonar=sonar)


def _box(n=100, wall=2):
    occ = np.zeros((n, n), bool)
    occ[:wall] = occ[-wall:] = True
    occ[:, :wall] = occ[:, -wall:] = True
    return occ


def _world(occ):
    return World("test", occ, GridFrame(occ.shape, RES))


def test_wall_at_known_distance():
    world = _world(_box())
    robot = _robot()
    r_body = robot.body_radius_m
    for x in (0.08, 0.12, 0.15):
        # Heading pi: sonar 0 faces the left wall, whose free side is at x = 0.02 m.
        ranges = cast_ring(world, Pose(x, 0.5, math.pi), robot)
        assert ranges[0] == pytest.approx(x - r_body - 0.02, abs=RES)
        # Far from every other wall: sonar 12 looks at the open room.
        assert ranges[12] == robot.sonar.range_m


def test_circle_seen_from_every_bearing():
    n = 120
    vv, uu = np.mgrid[0:n, 0:n] + 0.5
    radius_cells = 12.0
    occ = np.hypot(uu - 60, vv - 60) < radius_cells
    world = _world(occ)
    robot = _robot()  # incidence rule on (22.5 degrees)
    gap_m = 0.06
    centre_dist_m = radius_cells * RES + robot.body_radius_m + gap_m
    for bearing in np.linspace(0, 2 * np.pi, 72, endpoint=False):
        x = 0.6 + centre_dist_m * math.cos(bearing)
        y = 0.6 + centre_dist_m * math.sin(bearing)
        heading = bearing + math.pi  # sonar 0 looks at the centre
        ranges = cast_ring(world, Pose(x, y, heading), robot)
        assert abs(ranges[0] - gap_m) <= RES, bearing


def test_raw_cell_faces_lose_round_obstacles_smoothed_normals_do_not():
    n = 120
    vv, uu = np.mgrid[0:n, 0:n] + 0.5
    occ = np.hypot(uu - 60, vv - 60) < 12
    world = _world(occ)
    robot = _robot()
    d = 0.2 * math.sqrt(0.5)
    pose = Pose(0.6 + d, 0.6 + d, -3 * math.pi / 4)
    smoothed = cast_ring(world, pose, robot)
    faces = cast_ring(world, pose, robot, sigma_cells=0)
    # Seen along the diagonal the raster's faces are all at 45 degrees incidence.
    assert smoothed[0] < robot.sonar.range_m
    assert faces[0] > smoothed[0] + 2 * RES


def test_incidence_rule_silences_oblique_walls():
    world = _world(_box())
    pose = Pose(0.1, 0.5, math.pi)
    on = _robot()
    off = _robot(incidence=None)
    # Sonar k looks at 15 k degrees; the left wall's normal is at heading pi.
    r_on = cast_ring(world, pose, on)
    r_off = cast_ring(world, pose, off)
    assert r_on[0] < on.sonar.range_m
    assert r_off[0] < off.sonar.range_m
    # 45 degrees off the normal: the whole cone (37.5..52.5 deg) is beyond 22.5 degrees.
    assert r_on[3] == on.sonar.range_m
    assert r_off[3] < off.sonar.range_m
    sensor_gap_m = 0.1 - 0.02 - 0.0285 * math.cos(math.pi / 4)
    assert r_off[3] == pytest.approx(sensor_gap_m / math.cos(math.radians(37.5)), abs=RES)


def test_noise_seeded_and_only_on_echoes():
    world = _world(_box())
    robot = _robot(noise=0.005)
    pose = Pose(0.08, 0.5, math.pi)
    a = cast_ring(world, pose, robot, rng=7)
    b = cast_ring(world, pose, robot, rng=7)
    c = cast_ring(world, pose, robot, rng=8)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)
    clean = cast_ring(world, pose, robot)
    echo = clean < robot.sonar.range_m
    assert echo.any()
    assert (~echo).any()
    # No echo stays exactly max range; echoes move, and stay within [0, range].
    assert np.all(a[~echo] == robot.sonar.range_m)
    assert not np.array_equal(a[echo], clean[echo])
    assert np.all((a >= 0) & (a <= robot.sonar.range_m))


def test_clipping_to_range_and_zero():
    world = _world(_box())
    robot = _robot(noise=0.5)  # huge noise: every echo clips to a bound
    pose = Pose(0.05, 0.5, math.pi)
    r = np.concatenate([cast_ring(world, pose, robot, rng=s) for s in range(10)])
    assert np.all((r >= 0) & (r <= robot.sonar.range_m))
    assert np.any(r == 0.0)


def test_surface_normals_point_out_of_walls():
    occ = _box(40, wall=3)
    normals = surface_normals(occ)
    # Free cell next to the left wall: normal points +u; next to the top wall: +v.
    assert normals[0, 20, 3] == pytest.approx(1.0, abs=0.05)
    assert normals[1, 3, 20] == pytest.approx(1.0, abs=0.05)
    with pytest.raises(InvalidParameterError, match="sigma_cells"):
        surface_normals(occ, sigma_cells=0)


def test_pose_must_be_finite():
    with pytest.raises(InvalidParameterError, match="pose"):
        cast_ring(_world(_box()), Pose(math.nan, 0.5, 0.0), _robot())


worlds = st.integers(0, 2**32 - 1).map(lambda s: np.random.default_rng(s).random((40, 40)) < 0.08)


@settings(max_examples=60, deadline=None)
@given(
    occ=worlds,
    u=st.floats(5.0, 35.0),
    v=st.floats(5.0, 35.0),
    # Rays along a grid line from a sensor on one are ambiguous by a rounding error (which
    # side the line is on); keep every ray off the axes, which are multiples of 3.75 degrees
    # away from theta here.
    theta=st.floats(-math.pi, math.pi).filter(
        lambda t: abs(math.remainder(t, math.pi / 48)) > 1e-6
    ),
)
def test_ring_is_nearest_echo_of_exact_casts(occ, u, v, theta):
    """Rule off, no noise: each sonar reads the minimum first-hit distance over its rays."""
    robot = _robot(incidence=None)
    world = _world(occ)
    x, y = (float(a) for a in world.frame.image_to_world(u, v))
    ranges = cast_ring(world, Pose(x, y, theta), robot)
    spec = robot.sonar
    body = robot.body_radius_m / RES
    range_cells = spec.range_m / RES
    for k, mount in enumerate(spec.angles_rad()):
        su = u + body * math.cos(theta + mount)
        sv = v - body * math.sin(theta + mount)
        best = min(
            first_hit_distance(
                occ, su, sv, math.cos(theta + mount + o), -math.sin(theta + mount + o),
                range_cells,
            )
            for o in spec.ray_offsets_rad()
        )
        assert ranges[k] == pytest.approx(best * RES, abs=1e-9)


@settings(max_examples=400, deadline=None)
@given(
    occ=worlds,
    u=st.floats(0.0, 39.999),
    v=st.floats(0.0, 39.999),
    angle=st.floats(-math.pi, math.pi),
    t_end=st.floats(0.0, 20.0),
    grid_aligned=st.booleans(),
)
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
@given(
    occ=worlds,
    u=st.floats(0.0, 39.999),
    v=st.floats(0.0, 39.999),
    angle=st.floats(-math.pi, math.pi),
    snap=st.sampled_from(["none", "start", "angle", "both"]),
)
def test_free_range_table_is_a_lower_bound_of_the_exact_cast(occ, u, v, angle, snap):
    """No ray from a cell within a direction bin meets a wall before the table says."""
    if snap in {"start", "both"}:  # cell edges and vertices
        u, v = math.floor(u * 2) / 2, math.floor(v * 2) / 2
    if snap in {"angle", "both"}:  # bin edges, which include the axes and diagonals
        angle = round(angle / (2 * math.pi / FREE_BINS)) * (2 * math.pi / FREE_BINS)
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


@settings(max_examples=150, deadline=None)
@given(
    occ=worlds,
    u=st.floats(4.0, 36.0),
    v=st.floats(4.0, 36.0),
    theta=st.floats(-math.pi, math.pi),
)
def test_ring_with_table_equals_ring_without(occ, u, v, theta):
    """The free-range table and strip tests only skip work: same ranges bit for bit."""
    robot = KHEPERA  # incidence rule on
    ring = SonarRing.from_robot(robot)
    padded, masks, pad = ring_raster(occ, ring.range_m / RES)
    normals = surface_normals(occ)
    noise = np.random.default_rng(0).standard_normal(ring.count) * 0.002
    outs = []
    for table in (np.zeros(0, np.uint8), free_range_table(occ, ring.range_m / RES)):
        out = np.empty(ring.count)
        ring_kernel(
            padded, masks, pad, normals, ring.geometry, u, v, math.cos(theta), math.sin(theta),
            robot.body_radius_m / RES, ring.range_m / RES, ring.cos_max_incidence, RES, noise,
            out, theta, ring.ray_angles(), table,
        )
        outs.append(out.tobytes())
    assert outs[0] == outs[1]

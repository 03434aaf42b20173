import math
import time
from dataclasses import replace

import numpy as np
import pytest

from toponav.errors import InvalidParameterError, OutOfMapError
from toponav.frame import GridFrame
from toponav.mapping import InverseSonarModel, OccupancyGrid
from toponav.robot import load_robot
from toponav.simulator import Simulator
from toponav.types import Command, Pose
from toponav.world.core import World

RES = 0.01
N = 40  # a 0.40 m square map
WALL = 3  # wall thickness in cells: the free room is [0.03, 0.37]^2
ROBOT = load_robot("khepera")


def square_room():
    occupied = np.zeros((N, N), bool)
    occupied[:WALL] = occupied[-WALL:] = True
    occupied[:, :WALL] = occupied[:, -WALL:] = True
    return occupied, GridFrame((N, N), RES)


def room_ranges(pose, robot=ROBOT, *, rng=None, lo=WALL * RES, hi=(N - WALL) * RES):
    """Exact ranges in the square room [lo, hi]^2: nearest wall hit of each cone's rays.

    Like the simulated sonar: a ray meeting its wall at more than ``max_incidence_rad`` from
    the wall normal returns no echo (a specular reflection).
    """
    sonar = robot.sonar
    cos_max = -1.0 if sonar.max_incidence_rad is None else math.cos(sonar.max_incidence_rad)
    out = np.empty(sonar.count)
    for k, mount in enumerate(sonar.angles_rad()):
        phi = pose.theta_rad + mount
        sx = pose.x_m + robot.body_radius_m * math.cos(phi)
        sy = pose.y_m + robot.body_radius_m * math.sin(phi)
        best = sonar.range_m
        for off in sonar.ray_offsets_rad():
            dx, dy = math.cos(phi + off), math.sin(phi + off)
            # the wall the ray meets first, and the ray's cosine to that wall's normal
            hits = [
                ((hi - s) / d if d > 0 else (lo - s) / d, abs(d))
                for s, d in ((sx, dx), (sy, dy))
                if abs(d) > 1e-12
            ]
            t, cos_inc = min(hits)
            if cos_inc >= cos_max:
                best = min(best, t)
        out[k] = best
    if rng is not None:
        noisy = out + rng.normal(0.0, sonar.noise_std_m, out.shape)
        out = np.where(out < sonar.range_m, np.clip(noisy, 0.0, sonar.range_m), out)
    return out


def centre_distance(frame, x, y):
    rows, cols = np.mgrid[0 : frame.rows, 0 : frame.cols]
    cx, cy = frame.cell_to_world(rows, cols)
    return np.hypot(cx - x, cy - y)


def face_cells(occupied):
    """Occupied cells with a free 4-neighbour: the wall surface the sonars can see."""
    free = ~occupied
    near_free = np.zeros_like(occupied)
    near_free[1:] |= free[:-1]
    near_free[:-1] |= free[1:]
    near_free[:, 1:] |= free[:, :-1]
    near_free[:, :-1] |= free[:, 1:]
    return occupied & near_free


def head_on(occupied, frame, x, y, *, max_angle_rad, max_dist_m):
    """Wall-surface cells seen from (x, y) within max_angle_rad of their wall's normal."""
    face = face_cells(occupied)
    free = (~occupied).astype(float)
    # inward normal (world x right, y up) from the free 4-neighbours
    nx = np.zeros(occupied.shape)
    ny = np.zeros(occupied.shape)
    nx[:, :-1] += free[:, 1:]
    nx[:, 1:] -= free[:, :-1]
    ny[1:] += free[:-1]
    ny[:-1] -= free[1:]
    rows, cols = np.mgrid[0 : frame.rows, 0 : frame.cols]
    cx, cy = frame.cell_to_world(rows, cols)
    vx, vy = x - cx, y - cy
    dist = np.hypot(vx, vy)
    norm = np.hypot(nx, ny) * np.maximum(dist, 1e-12)
    cos_angle = (vx * nx + vy * ny) / np.maximum(norm, 1e-12)
    return face & (cos_angle >= math.cos(max_angle_rad)) & (dist <= max_dist_m)


def turn_in_place(grid, x, y, *, turns=1, step_deg=1.0, rng=None, robot=ROBOT):
    for theta in np.deg2rad(np.arange(0.0, 360.0 * turns, step_deg)):
        pose = Pose(x, y, float(theta))
        grid.update(pose, room_ranges(pose, robot, rng=rng))


def cone_membership(frame, pose, robot=ROBOT, *, margin_cells=0.0, ranges=None):
    """Cells whose centre lies in some cone (grown by margin_cells) or under the body.

    With ``ranges``, each cone ends just short of its reading (its free part).
    """
    rows, cols = np.mgrid[0 : frame.rows, 0 : frame.cols]
    cx, cy = frame.cell_to_world(rows, cols)
    res = frame.resolution_m
    half = robot.sonar.aperture_rad / 2.0
    reach = robot.sonar.range_m + 2.0 * res
    member = np.hypot(cx - pose.x_m, cy - pose.y_m) < robot.body_radius_m
    for k, mount in enumerate(robot.sonar.angles_rad()):
        if ranges is not None:
            reach = ranges[k] - 1e-9
        phi = pose.theta_rad + mount
        ax, ay = math.cos(phi), math.sin(phi)
        px = cx - (pose.x_m + robot.body_radius_m * ax)
        py = cy - (pose.y_m + robot.body_radius_m * ay)
        t = px * ax + py * ay
        s = np.abs(-px * ay + py * ax)
        m = margin_cells * res
        inside = (t >= -m) & (s * math.cos(half) - t * math.sin(half) <= m)
        member |= inside & (np.hypot(px, py) < reach)
    return member


ROBOT_DIFFUSE = replace(ROBOT, sonar=replace(ROBOT.sonar, max_incidence_rad=None))


def test_turning_in_place_marks_walls_in_range_and_the_space_between():
    """A diffuse sonar (echo at any incidence) sees every wall cell in range."""
    occupied, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT_DIFFUSE)
    x, y = 0.12, 0.14  # 9 cm from the left wall, 11 cm from the bottom one
    turn_in_place(grid, x, y, robot=ROBOT_DIFFUSE)
    dist = centre_distance(frame, x, y)
    in_range = dist < ROBOT.body_radius_m + ROBOT.sonar.range_m - RES
    walls = face_cells(occupied) & in_range
    assert walls.sum() > 40
    assert np.all(grid.occupied_mask()[walls])
    free_in_range = ~occupied & in_range
    # every free cell in range is free, except in the row right in front of a wall, where the
    # arc of an oblique echo also falls; most of that row is free as well
    front = face_cells(~occupied) & free_in_range  # free cells touching a wall
    assert np.all(grid.free_mask()[free_in_range & ~front])
    assert np.mean(grid.free_mask()[front]) > 0.8
    # beyond the reach of any cone nothing changed
    far = dist > ROBOT.body_radius_m + ROBOT.sonar.range_m + 2.5 * RES
    assert far.sum() > 100
    assert np.all(grid.log_odds[far] == 0.0)


def test_turning_in_place_with_specular_sonar_marks_the_walls_it_faces():
    """With Webots' incidence rule only walls seen nearly head-on echo; those are occupied."""
    occupied, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    x, y = 0.12, 0.14
    turn_in_place(grid, x, y)
    reach = ROBOT.body_radius_m + ROBOT.sonar.range_m - RES
    facing = head_on(occupied, frame, x, y, max_angle_rad=math.radians(15.0), max_dist_m=reach)
    assert facing.sum() > 10
    assert np.all(grid.occupied_mask()[facing])
    in_range = centre_distance(frame, x, y) < reach
    front = face_cells(~occupied) & ~occupied
    assert np.all(grid.free_mask()[~occupied & in_range & ~front])
    assert np.count_nonzero(grid.occupied_mask() & ~occupied) <= 0.1 * (front & in_range).sum()


@pytest.mark.parametrize("theta", [0.0, 0.3, 1.1, 2.6])
def test_one_scan_changes_only_cells_in_its_cones(theta):
    _, frame = square_room()
    pose = Pose(0.17, 0.15, theta)
    grid = OccupancyGrid(frame, ROBOT)
    ranges = room_ranges(pose)
    grid.update(pose, ranges)
    changed = grid.log_odds != 0.0
    # a cell counts when its inscribed disc (half a cell) meets the cone
    allowed = cone_membership(frame, pose, margin_cells=0.5 + 1e-9)
    assert changed.sum() > 300
    assert not np.any(changed & ~allowed)
    # and every cell inside a cone nearer than its echo was cleared
    core = cone_membership(frame, pose, ranges=ranges)
    assert np.all(grid.log_odds[core] < 0.0)


def test_body_cells_are_free_after_an_update():
    _, frame = square_room()
    grid = OccupancyGrid.from_masks(
        frame, ROBOT, free=np.zeros((N, N), bool), occupied=np.ones((N, N), bool)
    )
    pose = Pose(0.2, 0.2, 0.0)
    grid.update(pose, room_ranges(pose))
    under = centre_distance(frame, 0.2, 0.2) < ROBOT.body_radius_m
    assert under.sum() > 20
    assert np.all(grid.log_odds[under] == grid.model.log_odds_min)


def test_noisy_repeated_scans_converge_to_the_true_walls():
    occupied, frame = square_room()
    noisy_robot = replace(ROBOT, sonar=replace(ROBOT.sonar, noise_std_m=0.003))
    grid = OccupancyGrid(frame, noisy_robot)
    rng = np.random.default_rng(7)
    positions = [(0.10, 0.10), (0.27, 0.12), (0.25, 0.27), (0.10, 0.27), (0.19, 0.19)]
    for x, y in positions:
        turn_in_place(grid, x, y, turns=2, step_deg=3.0, rng=rng, robot=noisy_robot)
    reach = ROBOT.body_radius_m + ROBOT.sonar.range_m - RES
    facing = np.zeros_like(occupied)
    for x, y in positions:
        facing |= head_on(occupied, frame, x, y, max_angle_rad=math.radians(15), max_dist_m=reach)
    walls = face_cells(occupied)
    front = face_cells(~occupied) & ~occupied
    interior = ~occupied & ~front
    assert facing.sum() > 45
    assert np.mean(grid.occupied_mask()[facing]) > 0.97
    assert not np.any(grid.free_mask()[facing])
    # walls seen only at steep angles give no echo (specular) and may read free: the
    # limitation of the sensor, not of the grid; most of the wall is still found
    assert np.mean(grid.occupied_mask()[walls]) > 0.7
    assert np.all(grid.free_mask()[interior])
    assert np.mean(grid.free_mask()[front]) > 0.9
    # nothing free is believed occupied except at most a few cells right at the walls
    assert np.count_nonzero(grid.occupied_mask() & ~occupied) <= 0.08 * front.sum()


def test_max_range_readings_mark_nothing_occupied():
    frame = GridFrame((100, 100), RES)
    grid = OccupancyGrid(frame, ROBOT)
    for theta in np.linspace(0.0, 2 * math.pi, 40):
        grid.update(Pose(0.5, 0.5, float(theta)), np.full(24, ROBOT.sonar.range_m))
    assert grid.occupied_count() == 0
    assert not grid.occupied_mask().any()
    seen = centre_distance(frame, 0.5, 0.5) < ROBOT.body_radius_m + ROBOT.sonar.range_m - RES
    assert np.all(grid.free_mask()[seen])
    # readings beyond range_m count as max range too
    grid.update(Pose(0.5, 0.5, 0.0), np.full(24, 2 * ROBOT.sonar.range_m))
    assert grid.occupied_count() == 0


def test_max_range_does_not_erase_a_known_wall():
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    turn_in_place(grid, 0.12, 0.14)
    walls = grid.occupied_mask().copy()
    # a specular "no echo" look at the same walls must not clear them
    for theta in np.deg2rad(np.arange(0.0, 360.0, 5.0)):
        grid.update(Pose(0.12, 0.14, float(theta)), np.full(24, ROBOT.sonar.range_m))
    assert np.all(grid.occupied_mask()[walls])
    # without the rule it would
    model = InverseSonarModel(max_range_stops_at_occupied=False)
    plain = OccupancyGrid.from_log_odds(frame, ROBOT, grid.log_odds, model)
    for _ in range(20):
        for theta in np.deg2rad(np.arange(0.0, 360.0, 5.0)):
            plain.update(Pose(0.12, 0.14, float(theta)), np.full(24, ROBOT.sonar.range_m))
    assert not np.all(plain.occupied_mask()[walls])


def test_clamping_lets_a_cell_change_its_mind():
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    pose = Pose(0.2, 0.2, 0.0)
    ranges = np.full(24, ROBOT.sonar.range_m)
    ranges[0] = 0.05  # an obstacle 5 cm ahead of sonar 0
    for _ in range(200):
        grid.update(pose, ranges)
    x_hit = 0.2 + ROBOT.body_radius_m + 0.055
    assert grid.log_odds_at(x_hit, 0.2) == grid.model.log_odds_max
    # the obstacle goes away: a bounded number of readings flips the cell back to free
    ranges[0] = 0.12
    flips = 0
    while grid.state_at(x_hit, 0.2) != "free":
        grid.update(pose, ranges)
        flips += 1
        assert flips < 20
    assert flips == math.ceil(
        (grid.model.log_odds_max - grid.model.free_threshold) / -grid.model.log_odds_free
    )


def test_counts_match_the_masks_and_masks_partition_the_grid():
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    rng = np.random.default_rng(3)
    for _ in range(60):
        pose = Pose(*rng.uniform(0.08, 0.32, 2), float(rng.uniform(-math.pi, math.pi)))
        ranges = room_ranges(pose, rng=rng)
        ranges[rng.random(24) < 0.2] = ROBOT.sonar.range_m
        grid.update(pose, ranges)
        assert grid.free_count() == np.count_nonzero(grid.free_mask())
        assert grid.occupied_count() == np.count_nonzero(grid.occupied_mask())
    total = grid.free_mask().astype(int) + grid.occupied_mask() + grid.unknown_mask()
    assert np.all(total == 1)
    assert grid.known_count() == N * N - np.count_nonzero(grid.unknown_mask())
    p = grid.probability()
    assert np.all((p > 0) & (p < 1))
    np.testing.assert_allclose(p, 1 / (1 + np.exp(-grid.log_odds)))
    assert grid.scans == 60


def test_same_scans_give_bitwise_equal_grids_and_copy_is_independent():
    _, frame = square_room()
    grids = []
    for _ in range(2):
        grid = OccupancyGrid(frame, ROBOT)
        turn_in_place(grid, 0.2, 0.2, step_deg=7.0, rng=np.random.default_rng(11))
        grids.append(grid)
    assert np.array_equal(grids[0].log_odds, grids[1].log_odds)
    clone = grids[0].copy()
    clone.update(Pose(0.1, 0.1, 0.0), np.full(24, 0.02))
    assert np.array_equal(grids[0].log_odds, grids[1].log_odds)
    assert not np.array_equal(clone.log_odds, grids[0].log_odds)
    assert clone.scans == grids[0].scans + 1


def test_log_odds_is_read_only():
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    with pytest.raises(ValueError, match="read-only"):
        grid.log_odds[0, 0] = 1.0


@pytest.mark.parametrize(("x", "y"), [(-0.01, 0.2), (0.2, 0.4001), (0.41, 0.41), (0.2, -1e-9)])
def test_points_outside_the_map_are_rejected(x, y):
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    with pytest.raises(OutOfMapError, match=r"outside the map"):
        grid.probability_at(x, y)
    with pytest.raises(OutOfMapError, match=r"outside the map"):
        grid.log_odds_at(x, y)
    with pytest.raises(OutOfMapError, match=r"pose .* outside the map"):
        grid.update(Pose(x, y, 0.0), np.full(24, 0.1))
    assert grid.scans == 0
    assert grid.known_count() == 0


def test_cells_outside_the_map_are_rejected():
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    with pytest.raises(OutOfMapError, match=r"row=40, col=0"):
        grid.log_odds_at_cell(40, 0)
    with pytest.raises(OutOfMapError, match=r"row=0, col=-1"):
        grid.log_odds_at_cell(0, -1)
    assert grid.log_odds_at_cell(39, 39) == 0.0
    assert grid.probability_at(0.005, 0.005) == 0.5


def test_a_robot_at_the_map_edge_updates_only_cells_inside():
    frame = GridFrame((30, 30), RES)
    grid = OccupancyGrid(frame, ROBOT)
    grid.update(Pose(0.01, 0.01, 0.0), np.full(24, 0.1))  # most cones point off the map
    assert grid.free_count() > 50
    assert grid.occupied_count() > 0


@pytest.mark.parametrize(
    ("ranges", "match"),
    [
        (np.full(23, 0.1), r"shape \(24,\)"),
        (np.r_[np.full(23, 0.1), np.nan], "finite and >= 0"),
        (np.r_[np.full(23, 0.1), -0.01], "finite and >= 0"),
        (np.r_[np.full(23, 0.1), np.inf], "finite and >= 0"),
    ],
)
def test_bad_ranges_are_rejected_and_change_nothing(ranges, match):
    _, frame = square_room()
    grid = OccupancyGrid(frame, ROBOT)
    with pytest.raises(InvalidParameterError, match=match):
        grid.update(Pose(0.2, 0.2, 0.0), ranges)
    assert np.all(grid.log_odds == 0.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"log_odds_free": 0.1},
        {"log_odds_occupied": -0.1},
        {"log_odds_free_max_range": 0.1},
        {"band_m": 0.0},
        {"log_odds_min": -0.1},
        {"occupied_threshold": 5.0},
        {"free_threshold": float("nan")},
    ],
)
def test_bad_model_parameters_name_themselves(kwargs):
    (name,) = kwargs
    with pytest.raises(InvalidParameterError, match=name):
        InverseSonarModel(**kwargs)


def test_from_masks_and_from_probability():
    _, frame = square_room()
    free = np.zeros((N, N), bool)
    occ = np.zeros((N, N), bool)
    free[5:10, 5:10] = True
    occ[20:22, :] = True
    grid = OccupancyGrid.from_masks(frame, "khepera", free=free, occupied=occ)
    assert np.array_equal(grid.free_mask(), free)
    assert np.array_equal(grid.occupied_mask(), occ)
    assert grid.known_count() == free.sum() + occ.sum()
    with pytest.raises(InvalidParameterError, match="overlap"):
        OccupancyGrid.from_masks(frame, ROBOT, free=free, occupied=free)
    p = np.full((N, N), 0.5)
    p[0, 0], p[0, 1], p[0, 2] = 0.0, 1.0, 0.2
    grid = OccupancyGrid.from_probability(frame, ROBOT, p)
    assert grid.state_at(0.005, 0.395) == "free"
    assert grid.state_at(0.015, 0.395) == "occupied"
    assert grid.log_odds_at_cell(0, 0) == grid.model.log_odds_min
    assert grid.probability_at(0.025, 0.395) == pytest.approx(0.2)
    assert grid.free_count() == 2
    with pytest.raises(InvalidParameterError, match=r"\[0, 1\]"):
        OccupancyGrid.from_probability(frame, ROBOT, p + 1.0)


@pytest.mark.slow
def test_update_of_a_scan_stays_within_budget():
    """Loose guard (shared CI machine): the benchmark measures the real figure."""
    frame = GridFrame((150, 150), RES)
    grid = OccupancyGrid(frame, ROBOT)
    rng = np.random.default_rng(0)
    scans = [
        (Pose(*rng.uniform(0.3, 1.2, 2), float(rng.uniform(0, 6.3))), rng.uniform(0.0, 0.15, 24))
        for _ in range(500)
    ]
    grid.update(*scans[0])
    times = []
    for pose, ranges in scans:
        t0 = time.perf_counter()
        grid.update(pose, ranges)
        times.append(time.perf_counter() - t0)
    assert float(np.median(times)) < 200e-6


def test_max_range_clears_no_further_than_its_floor():
    frame = GridFrame((100, 100), RES)
    grid = OccupancyGrid(frame, ROBOT)
    for _ in range(30):
        grid.update(Pose(0.5, 0.5, 0.0), np.full(24, ROBOT.sonar.range_m))
    under = centre_distance(frame, 0.5, 0.5) < ROBOT.body_radius_m
    assert np.all(grid.log_odds[under] == grid.model.log_odds_min)
    assert grid.log_odds[~under].min() == grid.model.log_odds_floor_max_range
    # a real echo further away is stronger evidence and goes below that floor
    for _ in range(30):
        grid.update(Pose(0.5, 0.5, 0.0), np.full(24, 0.14))
    assert grid.log_odds[~under].min() == grid.model.log_odds_min


def test_simulated_robot_turning_in_place_maps_the_walls_it_faces():
    """The same property with ranges from the simulator (ring cast, incidence rule, noise)."""
    occupied, frame = square_room()
    world = World("room", occupied, frame)
    sim = Simulator(world, ROBOT, seed=5)
    x, y = 0.12, 0.14
    obs = sim.reset(start=Pose(x, y, 0.0))
    grid = OccupancyGrid(frame, ROBOT)
    grid.update(obs.pose, obs.ranges_m)
    turn = Command(0.0, ROBOT.max_turn_rate_radps)
    steps = math.ceil(3 * 2 * math.pi / (ROBOT.max_turn_rate_radps * sim.dt_s))  # 3 turns
    for _ in range(steps):
        obs = sim.step(turn)
        grid.update(obs.pose, obs.ranges_m)
    assert obs.pose.distance_to(x, y) < 1e-9  # it turned in place
    reach = ROBOT.body_radius_m + ROBOT.sonar.range_m - RES
    facing = head_on(occupied, frame, x, y, max_angle_rad=math.radians(15.0), max_dist_m=reach)
    assert facing.sum() > 10
    assert np.all(grid.occupied_mask()[facing])
    dist = centre_distance(frame, x, y)
    front = face_cells(~occupied) & ~occupied
    assert np.all(grid.free_mask()[~occupied & (dist < reach) & ~front])
    assert (
        np.count_nonzero(grid.occupied_mask() & ~occupied) <= 0.1 * (front & (dist < reach)).sum()
    )
    far = dist > ROBOT.body_radius_m + ROBOT.sonar.range_m + 2.5 * RES
    assert np.all(grid.log_odds[far] == 0.0)

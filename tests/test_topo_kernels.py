"""Per-step grid kernels of the topological explorer against plain-numpy references."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from toponav.explore import graph_nav as gn
from toponav.explore import topo_kernels as tk
from toponav.explore.behaviours import sonar_geometry
from toponav.frame import GridFrame
from toponav.robot import load_robot

ROBOT = load_robot("khepera")
FREE_THR, OCC_THR = -0.4, 0.4


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10_000))
def test_segment_blocked_matches_a_brute_force_distance_test(seed):
    rng = np.random.default_rng(seed)
    lo = np.where(rng.random((30, 30)) < 0.03, 4.0, -4.0)
    echo = rng.random((30, 30)) < 0.01
    u0, v0, u1, v1 = rng.uniform(3, 27, size=4)
    radius = float(rng.uniform(1.0, 4.0))
    got = tk.segment_blocked_kernel(lo, echo, OCC_THR, u0, v0, u1, v1, radius)
    rows, cols = np.nonzero((lo > OCC_THR) | echo)
    pu, pv = cols + 0.5 - u0, rows + 0.5 - v0
    du, dv = u1 - u0, v1 - v0
    t = np.clip((pu * du + pv * dv) / (du * du + dv * dv), 0, 1)
    dist = np.hypot(pu - t * du, pv - t * dv)
    assert got == bool(np.any(dist < radius + math.sqrt(0.5)))


def test_frontier_count_matches_the_full_frontier_mask():
    rng = np.random.default_rng(2)
    lo = rng.choice([-4.0, 0.0, 4.0], size=(40, 40), p=[0.5, 0.3, 0.2])
    none = np.zeros(lo.shape, dtype=bool)
    frame = GridFrame(lo.shape, 0.01)
    dr, dc = gn.disc_offsets(8.0)
    frontier = gn.frontier_mask(lo < FREE_THR, (lo >= FREE_THR) & (lo <= OCC_THR))
    frontier[[0, -1], :] = frontier[:, [0, -1]] = False  # the kernel skips the border ring
    for u, v in ((20.3, 20.7), (5.5, 30.2), (35.1, 8.8)):
        x, y = frame.image_to_world(u, v)
        ref = gn.count_in_discs(frontier, frame, np.array([[x, y]]), 0.08)[0]
        got = tk.frontier_count_kernel(lo, none, none, u, v, dr, dc, FREE_THR, OCC_THR)
        assert got == ref
        # Counting up to a stop tells "at least that many" the same way.
        for stop in (1, 5, ref, ref + 1):
            early = tk.frontier_count_kernel(lo, none, none, u, v, dr, dc, FREE_THR, OCC_THR, stop)
            assert early == min(ref, stop)


def test_echoes_are_marked_a_cell_behind_and_cleared_under_the_body():
    geom = sonar_geometry(ROBOT)
    echo = np.zeros((60, 60), dtype=bool)
    echo[30, 30] = True  # under the body: must be cleared
    ranges = np.full(ROBOT.sonar.count, ROBOT.sonar.range_m)
    ranges[0] = 0.05  # straight ahead (+u), 5 cm from the rim
    body = ROBOT.body_radius_m / 0.01
    tk.mark_echoes(echo, ranges, geom.cos_a, geom.sin_a, 0.0, 30.5, 30.5, body, 0.01, 0.06)
    assert not echo[30, 30]
    expected_col = math.floor(30.5 + body + 5.0 + 1.0)
    assert echo[30, expected_col]
    assert np.count_nonzero(echo) == 1
    # Beyond the marking range nothing is added.
    ranges[0] = 0.1
    tk.mark_echoes(echo, ranges, geom.cos_a, geom.sin_a, 0.0, 30.5, 30.5, body, 0.01, 0.06)
    assert np.count_nonzero(echo) == 1


def test_exposure_gives_up_only_cells_in_sight():
    lo = np.full((40, 40), -4.0)
    lo[:, 25:] = 0.0  # unknown right part; frontier at column 25
    lo[18:24, 22] = 4.0  # a known wall hides the frontier rows straight ahead
    echo = np.zeros(lo.shape, dtype=bool)
    exposure = np.zeros(lo.shape, dtype=np.float32)
    ignored = np.zeros(lo.shape, dtype=bool)
    dr, dc = gn.disc_offsets(12.0)
    added = 0
    for _ in range(5):
        added += tk.expose_kernel(
            lo, echo, exposure, ignored, 15.5, 20.5, dr, dc, FREE_THR, OCC_THR, 0.25, 1.0
        )
    assert added == np.count_nonzero(ignored) > 0
    assert not ignored[19:23, 25].any()  # behind the wall: no exposure
    assert ignored[:, 25].any()
    assert not ignored[:, :25].any()  # only frontier cells are given up

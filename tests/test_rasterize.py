from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from toponav.errors import InvalidParameterError
from toponav.frame import GridFrame
from toponav.world.rasterize import (
    Circle,
    Polygon,
    Segment,
    close_diagonal_gaps,
    has_diagonal_gap,
    polygon_inside,
    rasterize,
    rectangle,
    segment_cells,
)

FRAME = GridFrame((60, 80), 0.01, (0.0, 0.0))
FOUR = ndimage.generate_binary_structure(2, 1)

coord_x = st.floats(min_value=-0.05, max_value=0.85, allow_nan=False)
coord_y = st.floats(min_value=-0.05, max_value=0.65, allow_nan=False)
thickness = st.floats(min_value=0.0, max_value=0.03, allow_nan=False)
segments = st.builds(
    lambda x0, y0, x1, y1, t: Segment((x0, y0), (x1, y1), t),
    coord_x,
    coord_y,
    coord_x,
    coord_y,
    thickness,
)


@settings(max_examples=150, deadline=None)
@given(st.lists(segments, min_size=1, max_size=8))
def test_random_walls_have_no_diagonal_gap(walls):
    occ = rasterize(FRAME, walls)
    assert not has_diagonal_gap(occ)
    # each wall on its own is one 4-connected piece (where it lies inside the raster)
    for wall in walls:
        cells = segment_cells(FRAME, wall)
        if cells.any():
            _, count = ndimage.label(close_diagonal_gaps(cells), structure=FOUR)
            assert count == 1


@settings(max_examples=150, deadline=None)
@given(segments)
def test_supercover_holds_every_cell_the_centre_line_crosses(wall):
    cells = segment_cells(FRAME, wall)
    (x0, y0), (x1, y1) = wall.start, wall.end
    for t in np.linspace(0.0, 1.0, 400):
        x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        u, v = (float(a) for a in FRAME.world_to_image(x, y))
        # ties on grid lines are broken 1e-7 cell to one side on purpose
        if min(abs(u - round(u)), abs(v - round(v))) < 1e-6:
            continue
        r, c = math.floor(v), math.floor(u)
        if FRAME.contains_cell(r, c):
            assert cells[r, c]


def test_a_thin_diagonal_wall_blocks_a_four_connected_flood():
    occ = rasterize(FRAME, [Segment((0.0, 0.0), (0.6, 0.6), 0.0)])
    free = ~occ
    labels, _ = ndimage.label(free, structure=FOUR)
    # a free cell above-left of the wall and one below-right are in different regions
    assert labels[5, 5] != labels[55, 40]


def test_close_diagonal_gaps_fills_one_cell_and_leaves_input_alone():
    occ = np.zeros((4, 4), dtype=bool)
    occ[1, 1] = occ[2, 2] = True
    closed = close_diagonal_gaps(occ)
    assert occ.sum() == 2
    assert closed.sum() == 3
    assert closed[1, 2]
    assert not has_diagonal_gap(closed)
    anti = np.zeros((4, 4), dtype=bool)
    anti[1, 2] = anti[2, 1] = True
    assert close_diagonal_gaps(anti)[1, 1]


def test_thick_wall_width_matches_thickness():
    occ = rasterize(FRAME, [Segment((0.1, 0.305), (0.7, 0.305), 0.05)])
    col = occ[:, 40]
    assert 5 <= col.sum() <= 6


def test_circle_area_and_tiny_circle():
    frame = GridFrame((200, 200), 0.01)
    occ = rasterize(frame, [Circle((1.0, 1.0), 0.5)])
    assert occ.sum() == pytest.approx(math.pi * 50**2, rel=0.01)
    tiny = rasterize(frame, [Circle((0.503, 0.507), 0.001)])
    assert tiny.sum() == 1
    r, c = frame.world_to_cell(0.503, 0.507)
    assert tiny[int(r), int(c)]


def test_polygon_fill_matches_area_and_carving_frees_cells():
    frame = GridFrame((100, 100), 0.01)
    tri = Polygon(((0.1, 0.1), (0.9, 0.1), (0.1, 0.9)))
    inside = polygon_inside(frame, tri.points)
    assert inside.sum() == pytest.approx(0.5 * 80 * 80, rel=0.03)
    occ = rasterize(frame, [rectangle(0.2, 0.2, 0.6, 0.4, carve=True)], solid=True)
    assert (~occ).sum() == 40 * 20
    # y up: the carved box spans rows 60..79 (row 0 = top = y 1.0)
    assert not occ[60:80, 20:60].any()
    assert occ[59, 30]
    assert occ[80, 30]


@settings(max_examples=60, deadline=None)
@given(
    pts=st.lists(st.tuples(coord_x, coord_y), min_size=3, max_size=9),
    snap=st.booleans(),
)
def test_polygon_inside_is_the_even_odd_rule_at_every_centre(pts, snap):
    """Each centre: an odd number of edges crossing its scanline (half-open in y) at or
    left of it. Self-intersecting outlines and vertices on centres included."""
    if snap:  # vertices on cell centres and grid lines: the tie cases
        pts = [(round(x * 200) / 200, round(y * 200) / 200) for x, y in pts]
    inside = polygon_inside(FRAME, pts)
    xs = (np.arange(FRAME.cols) + 0.5) * FRAME.resolution_m
    ys = (FRAME.rows - np.arange(FRAME.rows) - 0.5) * FRAME.resolution_m
    expected = np.zeros(FRAME.shape, bool)
    for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1], strict=True):
        for row, y in enumerate(ys):
            if min(ay, by) <= y < max(ay, by):
                expected[row] ^= ax + (y - ay) * (bx - ax) / (by - ay) <= xs
    np.testing.assert_array_equal(inside, expected)


def test_boundary_occupies_everything_outside():
    frame = GridFrame((54, 54), 0.01, (-0.02, -0.02))
    occ = rasterize(frame, [], boundary=((0, 0), (0.5, 0), (0.5, 0.5), (0, 0.5)))
    assert (~occ).sum() == 50 * 50
    assert occ[:2].all()
    assert occ[:, -2:].all()


def test_bad_shapes_are_rejected():
    with pytest.raises(InvalidParameterError, match="thickness"):
        Segment((0, 0), (1, 1), -0.1)
    with pytest.raises(InvalidParameterError, match="radius"):
        Circle((0, 0), 0.0)
    with pytest.raises(InvalidParameterError, match="3 points"):
        Polygon(((0, 0), (1, 1)))
    with pytest.raises(InvalidParameterError, match="finite"):
        Segment((0, float("nan")), (1, 1))

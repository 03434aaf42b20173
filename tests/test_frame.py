import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from toponav.errors import InvalidParameterError, OutOfMapError
from toponav.frame import GridFrame


def test_lower_left_cell_is_last_row_first_col():
    frame = GridFrame((4, 5), 0.5, (-1.0, 2.0))
    row, col = frame.world_to_cell(-1.0 + 0.1, 2.0 + 0.1)
    assert (int(row), int(col)) == (3, 0)
    row, col = frame.world_to_cell(-1.0 + 5 * 0.5 - 0.01, 2.0 + 4 * 0.5 - 0.01)
    assert (int(row), int(col)) == (0, 4)


def test_cell_centre_of_top_left():
    frame = GridFrame((4, 5), 0.5, (-1.0, 2.0))
    x, y = frame.cell_to_world(0, 0)
    assert float(x) == pytest.approx(-0.75)
    assert float(y) == pytest.approx(2.0 + 4 * 0.5 - 0.25)


@given(st.integers(0, 49), st.integers(0, 29))
def test_cell_world_round_trip(row, col):
    frame = GridFrame((50, 30), 0.01, (0.3, -0.2))
    x, y = frame.cell_to_world(row, col)
    r, c = frame.world_to_cell(x, y)
    assert (int(r), int(c)) == (row, col)


def test_image_coordinates_invert():
    frame = GridFrame((7, 9), 0.02, (1.0, 1.0))
    u, v = frame.world_to_image(np.array([1.05, 1.1]), np.array([1.07, 1.13]))
    x, y = frame.image_to_world(u, v)
    np.testing.assert_allclose(x, [1.05, 1.1])
    np.testing.assert_allclose(y, [1.07, 1.13])


@pytest.mark.parametrize(("shape", "res"), [((0, 3), 0.1), ((3, 3), 0.0), ((3, 3), -1.0)])
def test_bad_frames_name_the_parameter(shape, res):
    with pytest.raises(InvalidParameterError, match=r"shape|resolution_m"):
        GridFrame(shape, res)


def test_out_of_map_point_is_named():
    frame = GridFrame((10, 10), 0.1)
    with pytest.raises(OutOfMapError, match="start"):
        frame.require_point(5.0, 0.5, name="start")
    frame.require_point(0.5, 0.5, name="start")

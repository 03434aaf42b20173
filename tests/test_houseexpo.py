from __future__ import annotations

import json

import pytest
from scipy import ndimage

from toponav.errors import MapFormatError
from toponav.world.houseexpo import houseexpo_world, load_houseexpo
from toponav.world.rasterize import has_diagonal_gap

FOUR = ndimage.generate_binary_structure(2, 1)


def test_upstream_example_loads_in_its_own_frame(shared_maps):
    world = load_houseexpo(shared_maps / "houseexpo" / "upstream_empty_example.json")
    assert world.name == "empty"
    assert world.metadata["room_num"] == 6
    assert world.free_area_m2 == pytest.approx(5.2 * 3.5, rel=0.01)
    r, c = (int(v) for v in world.frame.world_to_cell(2.6, 1.75))
    assert world.free[r, c]
    r, c = (int(v) for v in world.frame.world_to_cell(-0.02, 1.0))
    assert world.occupied[r, c]
    r, c = (int(v) for v in world.frame.world_to_cell(5.21, 1.0))
    assert world.occupied[r, c]
    assert not has_diagonal_gap(world.occupied)


def test_a_zero_width_slit_stays_a_wall():
    # a 1 m square with a wall (a slit of the polygon) from the bottom up to y = 0.7
    verts = [(0, 0), (0.5, 0), (0.5, 0.7), (0.5, 0), (1, 0), (1, 1), (0, 1)]
    world = houseexpo_world(verts)
    _labels, count = ndimage.label(world.free, structure=FOUR)
    assert count == 1  # connected over the top
    r, c = (int(v) for v in world.frame.world_to_cell(0.5, 0.3))
    assert world.occupied[r, c]
    # below the slit's top, left and right halves only meet through the gap above y = 0.7
    low = world.free.copy()
    top_row = int(world.frame.world_to_cell(0.5, 0.65)[0])
    low[: top_row + 1] = False
    _, halves = ndimage.label(low, structure=FOUR)
    assert halves == 2


def test_diagonal_house_has_no_leak():
    world = houseexpo_world([(0, 0), (1, 0.37), (0.6, 1.3), (-0.2, 0.9)], resolution_m=0.02)
    assert not has_diagonal_gap(world.occupied)
    assert world.occupied[0].all()
    assert world.occupied[:, 0].all()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "must be a JSON object"),
        ('{"id": "x"}', "missing required key 'verts'"),
        ('{"verts": [[0, 0], [1, 0]]}', ">= 3"),
        ('{"verts": [[0, 0], [1, "a"], [1, 1]]}', "verts\\[1\\]"),
    ],
)
def test_bad_files(tmp_path, content, message):
    path = tmp_path / "h.json"
    path.write_text(content)
    with pytest.raises(MapFormatError, match=message) as info:
        load_houseexpo(path)
    assert "h.json" in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(MapFormatError, match="not found"):
        load_houseexpo(tmp_path / "x.json")


def test_metadata_keeps_rooms(tmp_path):
    path = tmp_path / "abc.json"
    path.write_text(
        json.dumps(
            {
                "verts": [[0, 0], [1, 0], [1, 1]],
                "id": "abc",
                "room_category": {"kitchen": [[0, 0, 1, 1]]},
            }
        )
    )
    world = load_houseexpo(path)
    assert world.metadata["room_category"] == {"kitchen": [[0, 0, 1, 1]]}

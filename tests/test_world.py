from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from toponav.errors import InvalidParameterError, MapFormatError, UnknownNameError
from toponav.world import arena_names, load_ros_map, load_world

SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"


def _all_shared_maps() -> list[str]:
    if not SHARED_MAPS.is_dir():
        return [""]
    files = sorted((SHARED_MAPS / "grid").glob("*.yaml"))
    files += sorted((SHARED_MAPS / "houseexpo").glob("*.yaml"))
    files += sorted((SHARED_MAPS / "houseexpo").glob("*.json"))
    files += sorted((SHARED_MAPS / "mazes").glob("*.txt"))
    return [str(p.relative_to(SHARED_MAPS)) for p in files]


@pytest.mark.parametrize("relative", _all_shared_maps())
def test_every_shared_map_loads_as_a_world(shared_maps, relative):
    path = shared_maps / relative
    world = load_world(path)
    assert world.occupied.any()
    assert world.free.any()
    if path.suffix == ".yaml":
        assert np.array_equal(world.occupied, ~load_ros_map(path).free)


def test_the_shared_folder_holds_what_the_readme_says(shared_maps):
    # 19 grid maps, 12 HouseExpo renders + 1 JSON, 5 mazes
    assert len(_all_shared_maps()) == 37


def test_image_with_sibling_yaml(shared_maps):
    by_image = load_world(shared_maps / "grid" / "nav2_testmap.png")
    by_yaml = load_world(shared_maps / "grid" / "nav2_testmap.yaml")
    assert np.array_equal(by_image.occupied, by_yaml.occupied)
    assert by_image.frame == by_yaml.frame


def test_segmentation_png_without_yaml_is_a_clear_error(shared_maps):
    with pytest.raises(MapFormatError, match="needs its map yaml"):
        load_world(shared_maps / "grid" / "ipa_NLB_gt_segmentation.png")


def test_arena_names_and_resolution():
    for name in arena_names():
        assert load_world(name).name == name
    assert load_world("maze", resolution_m=0.02).frame.resolution_m == 0.02


def test_raster_map_refuses_another_resolution(shared_maps):
    with pytest.raises(InvalidParameterError, match="resolution_m"):
        load_world(shared_maps / "grid" / "nav2_testmap.yaml", resolution_m=0.01)


def test_arena_yaml_by_path(tmp_path):
    path = tmp_path / "box.yaml"
    path.write_text("size_m: [0.3, 0.3]\n")
    world = load_world(path)
    assert world.free_area_m2 == pytest.approx(0.09)


def test_unknown_name_and_unknown_format(tmp_path):
    with pytest.raises(UnknownNameError, match="did you mean 'office'"):
        load_world("offce")
    (tmp_path / "map.xyz").write_text("?")
    with pytest.raises(MapFormatError, match="cannot tell the map format"):
        load_world(tmp_path / "map.xyz")
    with pytest.raises(MapFormatError, match="file not found"):
        load_world(tmp_path / "absent.yaml")

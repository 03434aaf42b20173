from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from toponav.errors import MapFormatError
from toponav.world.ros_map import classify, load_ros_map, read_gray

# Collection-time copy of conftest's location (importlib mode cannot import conftest);
# the tests themselves take the ``shared_maps`` fixture, which fails under CI if missing.
SHARED_MAPS = Path(__file__).resolve().parents[2] / "shared" / "maps"
_CELLS = re.compile(
    r"### `([^`]+)\.(?:pgm|png)` \(\+ `([^`]+\.yaml)`.*?\n(?:- .*\n)*?"
    r"- Cells: free (\d+) \([^)]*\), occupied (\d+) \([^)]*\), unknown (\d+)"
)


def _readme_counts() -> list[tuple[str, int, int, int]]:
    readme = SHARED_MAPS / "README.md"
    if not readme.is_file():
        return []
    return [(y, int(f), int(o), int(u)) for _, y, f, o, u in _CELLS.findall(readme.read_text())]


COUNTS = _readme_counts()


def test_readme_lists_every_raster_map(shared_maps):
    maps = shared_maps
    yamls = sorted(p.name for p in (maps / "grid").glob("*.yaml"))
    yamls += sorted(p.name for p in (maps / "houseexpo").glob("*.yaml"))
    assert len(COUNTS) == 31
    assert sorted(c[0] for c in COUNTS) == sorted(yamls)


@pytest.mark.parametrize(("yaml_name", "free", "occupied", "unknown"), COUNTS or [("", 0, 0, 0)])
def test_shared_map_counts_follow_the_ros_three_way_rule(
    shared_maps, yaml_name, free, occupied, unknown
):
    maps = shared_maps
    path = next(maps.glob(f"*/{yaml_name}"))
    ros_map = load_ros_map(path)
    assert int(ros_map.free.sum()) == free
    assert int(ros_map.occupied.sum()) == occupied
    assert int(ros_map.unknown.sum()) == unknown
    # three disjoint masks covering the map
    total = ros_map.free.astype(int) + ros_map.occupied + ros_map.unknown
    assert (total == 1).all()
    world = ros_map.to_world()
    assert int(world.occupied.sum()) == occupied + unknown


def _write_map(tmp_path: Path, pixels, *, pil_mode="L", image_file="m.png", **keys) -> Path:
    Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode=None).convert(pil_mode).save(
        tmp_path / image_file
    )
    data = {
        "image": image_file,
        "resolution": 0.05,
        "origin": [1.0, 2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    data.update(keys)
    lines = [f"{k}: {v}" for k, v in data.items() if v is not None]
    path = tmp_path / "m.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_trinary_rule_negate_and_frame(tmp_path):
    pixels = np.array([[0, 205, 254], [255, 100, 0]])
    ros_map = load_ros_map(_write_map(tmp_path, pixels))
    # 100 -> p = 155/255 = 0.61: between the thresholds, so unknown
    assert ros_map.occupied.tolist() == [[True, False, False], [False, False, True]]
    assert ros_map.free.tolist() == [[False, False, True], [True, False, False]]
    assert ros_map.unknown.tolist() == [[False, True, False], [False, True, False]]
    assert ros_map.values.tolist() == [[100, -1, 0], [0, -1, 100]]
    assert ros_map.frame.shape == (2, 3)
    assert ros_map.frame.origin_xy_m == (1.0, 2.0)
    # row 0 is the top image row: its world y is the highest
    x, y = ros_map.frame.cell_to_world(0, 0)
    assert (float(x), float(y)) == pytest.approx((1.025, 2.075))
    negated = load_ros_map(_write_map(tmp_path, pixels, negate=1))
    assert negated.free.tolist() == [[True, False, False], [False, False, True]]
    assert negated.occupied.tolist() == [[False, True, True], [True, False, False]]


def test_scale_and_raw_modes():
    gray = np.array([[0.0, 128.0, 255.0]])
    free, occ, values = classify(
        gray, negate=False, occupied_thresh=0.65, free_thresh=0.196, mode="scale"
    )
    # 128 -> p = 0.498 -> 1 + 98 * (0.498 - 0.196) / (0.65 - 0.196) = 66.2
    assert values.tolist() == [[100, 66, 0]]
    assert free.tolist() == [[False, False, True]]
    assert occ.tolist() == [[True, False, False]]
    raw = np.array([[0.0, 50.0, 100.0, 255.0]])
    free, occ, values = classify(
        raw, negate=False, occupied_thresh=0.65, free_thresh=0.196, mode="raw"
    )
    assert values.tolist() == [[0, 50, 100, -1]]
    assert free.tolist() == [[True, False, False, False]]
    assert occ.tolist() == [[False, False, True, False]]


@pytest.mark.parametrize("mode", ["L", "RGB", "RGBA", "P", "LA", "1"])
def test_image_modes_expand_to_the_channel_mean(tmp_path, mode):
    pixels = np.array([[0, 255], [255, 0]], dtype=np.uint8)
    Image.fromarray(pixels).convert(mode).save(tmp_path / "g.png")
    assert read_gray(tmp_path / "g.png").tolist() == [[0.0, 255.0], [255.0, 0.0]]


def test_colour_gray_is_the_mean_and_alpha_is_ignored(tmp_path):
    rgba = np.zeros((1, 2, 4), dtype=np.uint8)
    rgba[0, 0] = (30, 60, 90, 0)  # fully transparent: alpha must not matter
    rgba[0, 1] = (255, 255, 255, 10)
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "c.png")
    assert read_gray(tmp_path / "c.png").tolist() == [[60.0, 255.0]]


def test_yaw_is_noted_and_ignored(tmp_path):
    ros_map = load_ros_map(_write_map(tmp_path, [[255]], origin=[0.0, 0.0, 1.0]))
    assert ros_map.metadata["origin_yaw_rad"] == 1.0
    assert "ignored" in ros_map.metadata["note"]
    assert "note" in ros_map.to_world().metadata


@pytest.mark.parametrize(
    ("keys", "message"),
    [
        ({"resolution": None}, "missing required key.*resolution"),
        ({"image": None}, "missing required key.*image"),
        ({"negate": None, "free_thresh": None}, "negate, free_thresh"),
        ({"resolution": "fine"}, "'resolution' must be a number"),
        ({"resolution": 0}, "'resolution' must be > 0"),
        ({"resolution": -0.05}, "'resolution' must be > 0"),
        ({"origin": "[1, 2]"}, "'origin' must be \\[x, y, yaw\\]"),
        ({"origin": "[a, 2, 0]"}, "'origin' must be"),
        ({"negate": 2}, "'negate' must be 0 or 1"),
        ({"occupied_thresh": 1.5}, "'occupied_thresh' must be in \\[0, 1\\]"),
        ({"free_thresh": -0.1}, "'free_thresh' must be in \\[0, 1\\]"),
        ({"free_thresh": 0.7}, "must be below 'occupied_thresh'"),
        ({"occupied_thresh": "high"}, "'occupied_thresh' must be a number"),
        ({"mode": "fancy"}, "'mode' must be one of trinary, scale, raw"),
        ({"image": "nope.png"}, "nope.png: image file not found"),
    ],
)
def test_bad_yaml_gives_one_clear_error(tmp_path, keys, message):
    path = _write_map(tmp_path, [[0, 255]], **keys)
    with pytest.raises(MapFormatError, match=message) as info:
        load_ros_map(path)
    assert "m.yaml" in str(info.value)
    assert "\n" not in str(info.value)


def test_truncated_non_image_and_unparsable_files(tmp_path):
    path = _write_map(tmp_path, np.tile(np.arange(256, dtype=np.uint8), (64, 1)))
    data = (tmp_path / "m.png").read_bytes()
    (tmp_path / "m.png").write_bytes(data[: len(data) // 2])
    with pytest.raises(MapFormatError, match=r"m\.yaml: image .*m\.png: not a readable image"):
        load_ros_map(path)
    (tmp_path / "m.png").write_text("P5 this is not an image\n")
    with pytest.raises(MapFormatError, match="not a readable image"):
        load_ros_map(path)
    path.write_text("image: [unclosed\n")
    with pytest.raises(MapFormatError, match=r"m\.yaml: not valid YAML"):
        load_ros_map(path)
    path.write_text("- just\n- a list\n")
    with pytest.raises(MapFormatError, match="must be a mapping"):
        load_ros_map(path)
    with pytest.raises(MapFormatError, match=r"missing\.yaml: map yaml file not found"):
        load_ros_map(tmp_path / "missing.yaml")


def test_masks_are_read_only(tmp_path):
    ros_map = load_ros_map(_write_map(tmp_path, [[0, 255]]))
    with pytest.raises(ValueError, match="read-only"):
        ros_map.free[0, 0] = True

from __future__ import annotations

import subprocess
import sys

import pytest
from PIL import Image

from toponav.cli import main


def test_list_shows_every_arena_with_numbers(capsys):
    assert main(["arenas"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:2] == ["arena", "size"]
    rows = {line.split()[0]: line.split() for line in out[1:]}
    assert list(rows) == ["open-room", "radial-maze", "maze", "office", "aaai"]
    assert rows["office"][1:4] == ["1.54", "x", "1.54"]
    assert int(rows["office"][4]) == 154 * 154
    assert 1.8 < float(rows["office"][5]) < 2.25


def test_plot_writes_one_png_per_arena(tmp_path, capsys):
    assert main(["arenas", "--plot", str(tmp_path / "pics")]) == 0
    capsys.readouterr()
    pngs = sorted(p.name for p in (tmp_path / "pics").glob("*.png"))
    assert pngs == ["aaai.png", "maze.png", "office.png", "open-room.png", "radial-maze.png"]
    with Image.open(tmp_path / "pics" / "maze.png") as img:
        assert img.size[0] > 300


def test_show_describes_a_map_file(shared_maps, capsys):
    assert main(["arenas", "--show", str(shared_maps / "grid" / "nav2_testmap.yaml")]) == 0
    out = capsys.readouterr().out
    assert "71 cells" in out
    assert "yaw 1.0 rad ignored" in out


@pytest.mark.parametrize(
    ("target", "message"),
    [
        ("ofice", "did you mean 'office'"),
        ("missing.yaml", "file not found"),
        ("bad.yaml", "'resolution' must be > 0"),
        ("broken.png", "not a readable image"),
    ],
)
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, monkeypatch, target, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.yaml").write_text(
        "image: bad.png\nresolution: 0\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00")
    (tmp_path / "broken.yaml").write_text(
        "image: broken.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    assert main(["arenas", "--show", target]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("toponav arenas: error: ")
    assert message in lines[0]
    assert captured.out == ""


def test_subprocess_exit_status_and_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "toponav.cli", "arenas", "--show", "radial"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "did you mean 'radial-maze'" in proc.stderr

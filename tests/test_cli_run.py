"""``toponav run``: output folder, exit statuses, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from toponav.cli import main

ROOM = """\
name: cli-room
description: a small room
size_m: [0.3, 0.25]
outer_wall_m: 0.02
wall_m: 0.015
shapes:
  - {type: circle, center: [0.15, 0.12], radius: 0.025}
"""


@pytest.fixture
def room(tmp_path: Path) -> str:
    path = tmp_path / "room.yaml"
    path.write_text(ROOM, encoding="utf-8")
    return str(path)


def test_help_lists_the_options(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for option in ("--world", "--planner", "--seed", "--start", "--max-sim-time", "--out"):
        assert option in out


@pytest.mark.slow
def test_run_writes_result_map_and_pictures(room, tmp_path, capsys):
    out = tmp_path / "out"
    status = main(
        ["run", "--world", room, "--planner", "value-iteration", "--seed", "2",
         "--max-sim-time", "300", "--out", str(out)]
    )  # fmt: skip
    assert status == 0
    data = json.loads((out / "result.json").read_text())
    assert data["planner"] == "value-iteration"
    assert data["seed"] == 2
    assert data["status"] in {"complete", "timeout", "stuck"}
    for name in ("map.yaml", "map.pgm", "trajectory.png", "cost_matrix.png"):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "graph.json").exists()  # value iteration has no graph
    summary = capsys.readouterr().out
    assert "result.json" in summary
    # The learned map reads back as a world of the same shape.
    from toponav.world import load_world  # noqa: PLC0415

    assert load_world(out / "map.yaml").frame.shape == load_world(room).frame.shape


def test_start_inside_a_wall_exits_2_with_one_line(room, tmp_path, capsys):
    status = main(
        ["run", "--world", room, "--planner", "value-iteration", "--start", "0.15,0.12,0",
         "--out", str(tmp_path / "x"), "--quiet"]
    )  # fmt: skip
    assert status == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "occupied" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("start", ["1,2", "a,b,c", "1,2,nan"])
def test_malformed_start_exits_2(room, tmp_path, capsys, start):
    status = main(
        ["run", "--world", room, "--planner", "value-iteration", f"--start={start}",
         "--out", str(tmp_path / "x"), "--quiet"]
    )  # fmt: skip
    assert status == 2
    assert "--start must be X,Y,THETA" in capsys.readouterr().err


def test_unknown_planner_exits_2(room, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["run", "--world", room, "--planner", "nope"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err

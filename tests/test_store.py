"""The results store: keys, round trips, and durability across processes."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
from dataclasses import dataclass

import pytest

from toponav.errors import InvalidParameterError
from toponav.experiment.store import (
    ResultStore,
    config_to_dict,
    pack_artifacts,
    trial_key,
    unpack_artifacts,
)
from toponav.types import Pose


@dataclass(frozen=True)
class _Config:
    world: str
    planner: str
    seed: int
    start: Pose | None = None
    planner_params: tuple = ()


def test_key_depends_on_every_field_and_on_the_version():
    base = _Config("office", "topological", 0, Pose(0.1, 0.2, 0.3))
    variants = [
        _Config("maze", "topological", 0, Pose(0.1, 0.2, 0.3)),
        _Config("office", "frontier", 0, Pose(0.1, 0.2, 0.3)),
        _Config("office", "topological", 1, Pose(0.1, 0.2, 0.3)),
        _Config("office", "topological", 0, Pose(0.1, 0.2, 0.30000000000000004)),
        _Config("office", "topological", 0, Pose(0.1, 0.2, 0.3), (("a", 1),)),
    ]
    keys = {trial_key(base)} | {trial_key(v) for v in variants}
    assert len(keys) == len(variants) + 1
    assert trial_key(base, version="9.9") != trial_key(base)
    # Equal configurations give equal keys, whatever object holds them.
    assert trial_key(base) == trial_key(config_to_dict(base))


def test_config_dict_is_json_plain():
    cfg = config_to_dict(_Config("w", "p", 3, Pose(1.0, 2.0, 0.5), (("k", 2.5),)))
    assert cfg["start"] == {"x_m": 1.0, "y_m": 2.0, "theta_rad": 0.5}
    assert cfg["planner_params"] == [["k", 2.5]]
    with pytest.raises(InvalidParameterError, match="config"):
        config_to_dict(42)


def test_put_and_read_back(tmp_path):
    cfg = _Config("office", "topological", 2, Pose(0.5, 0.5, 0.0))
    key = trial_key(cfg)
    art = {"map": {"rows": 2, "data": "abc"}, "trajectory": [[0.0, 1.0]]}
    with ResultStore(tmp_path / "r.sqlite") as store:
        store.put(
            key,
            cfg,
            status="ok",
            result={"sim_time_s": 12.5},
            samples={"t_s": [0, 1], "coverage": [0.0, 0.5]},
            artifacts=art,
            wall_s=0.3,
        )
        store.put(
            "k2",
            {"world": "maze", "planner": "frontier", "seed": 0},
            status="error",
            error="Traceback ...\nValueError: boom",
        )
        with pytest.raises(InvalidParameterError, match="status"):
            store.put("k3", cfg, status="weird")
    with ResultStore(tmp_path / "r.sqlite") as store:
        assert len(store) == 2
        assert store.done_keys() == {key, "k2"}
        assert store.done_keys(include_errors=False) == {key}
        row = store.get(key)
        assert row.result == {"sim_time_s": 12.5}
        assert row.artifacts == art
        assert row.samples["coverage"] == [0.0, 0.5]
        assert (row.world, row.planner, row.status) == ("office", "topological", "ok")
        err = store.get("k2")
        assert err.status == "error"
        assert "boom" in err.error
        assert store.get("missing") is None
        assert [r.key for r in store.rows(["k2"])] == ["k2"]


def test_replacing_a_row_keeps_one_row(tmp_path):
    with ResultStore(tmp_path / "r.sqlite") as store:
        for value in (1.0, 2.0):
            store.put(
                "k", {"world": "w", "planner": "p", "seed": 0}, status="ok", result={"v": value}
            )
        assert len(store) == 1
        assert store.get("k").result == {"v": 2.0}


def test_wal_mode_and_artifact_round_trip(tmp_path):
    path = tmp_path / "r.sqlite"
    ResultStore(path).close()
    with sqlite3.connect(path) as conn:
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert unpack_artifacts(pack_artifacts({"a": [1, 2]})) == {"a": [1, 2]}
    assert pack_artifacts(None) is None


def test_row_committed_before_a_hard_kill_survives(tmp_path):
    """A writer killed with os._exit right after put (no close) keeps its row."""
    path = tmp_path / "r.sqlite"
    code = (
        "import os, sys\n"
        "from toponav.experiment.store import ResultStore\n"
        f"s = ResultStore({str(path)!r})\n"
        "s.put('k', {'world': 'w', 'planner': 'p', 'seed': 0}, status='ok', result={'x': 1})\n"
        "os._exit(9)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], check=False, timeout=60)
    assert proc.returncode == 9
    with ResultStore(path) as store:
        assert store.get("k").result == {"x": 1}

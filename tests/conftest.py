"""Shared fixtures: where the real maps are, and how their absence is treated."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_MAPS = Path(__file__).resolve().parents[1].parent / "shared" / "maps"


def shared_maps_dir() -> Path:
    """The folder of real maps; fail under CI (``CI`` set) and skip elsewhere when missing."""
    if SHARED_MAPS.is_dir():
        return SHARED_MAPS
    if os.environ.get("CI"):
        pytest.fail(f"CI is set but the shared maps are missing at {SHARED_MAPS}")
    pytest.skip(f"shared maps not found at {SHARED_MAPS}")
    raise AssertionError  # unreachable: pytest.skip raises


def shared_map_files() -> list[Path]:
    """Every loadable map in the shared folder: ROS yaml, HouseExpo yaml/json, mazes.

    Returns an empty list when the folder is missing; tests using it call
    :func:`shared_maps_dir` first so that absence fails under CI.
    """
    if not SHARED_MAPS.is_dir():
        return []
    files = sorted((SHARED_MAPS / "grid").glob("*.yaml"))
    files += sorted((SHARED_MAPS / "houseexpo").glob("*.yaml"))
    files += sorted((SHARED_MAPS / "houseexpo").glob("*.json"))
    files += sorted((SHARED_MAPS / "mazes").glob("*.txt"))
    return files


@pytest.fixture
def shared_maps() -> Path:
    """Path of ``../shared/maps`` (fails under CI if missing)."""
    return shared_maps_dir()

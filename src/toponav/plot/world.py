"""Pictures of worlds: one arena per PNG, and an overview sheet of several."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from toponav.world.core import World

_WALL = "#2b2b2b"
_FREE = "#f7f5ef"
_UNREACHABLE = "#c9a66b"


def _draw(ax, world: World, reachable: np.ndarray | None, title: str | None) -> None:
    image = world.occupied.astype(np.uint8)
    colours = [_FREE, _WALL]
    if reachable is not None:
        image = np.where(world.free & ~reachable, 2, image)
        colours.append(_UNREACHABLE)
    width, height = world.frame.size_m
    ox, oy = world.frame.origin_xy_m
    ax.imshow(
        image,
        cmap=ListedColormap(colours),
        vmin=0,
        vmax=len(colours) - 1,
        extent=(ox, ox + width, oy, oy + height),
        interpolation="nearest",
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    rows, cols = world.frame.shape
    subtitle = (
        f"{width:.2f} x {height:.2f} m, {rows * cols} cells, free {world.free_area_m2:.2f} m²"
    )
    ax.set_title(f"{title or world.name}\n{subtitle}", fontsize=9)


def plot_world(
    world: World,
    path: str | Path,
    *,
    reachable: np.ndarray | None = None,
    title: str | None = None,
    dpi: int = 120,
) -> Path:
    """Draw one world to a PNG: walls dark, free space light.

    Parameters
    ----------
    world : World
    path : str or Path
        Output PNG.
    reachable : ndarray of bool, optional
        Free cells the robot's body can reach; other free cells are drawn ochre.
    title : str, optional
        Defaults to the world's name.
    dpi : int
    """
    path = Path(path)
    fig, ax = plt.subplots(figsize=(4.2, 4.4), constrained_layout=True)
    try:
        _draw(ax, world, reachable, title)
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path


def plot_worlds_sheet(
    worlds: Sequence[World],
    path: str | Path,
    *,
    reachable: Sequence[np.ndarray | None] | None = None,
    dpi: int = 110,
) -> Path:
    """Draw several worlds side by side on one PNG (the README's arena overview)."""
    path = Path(path)
    count = len(worlds)
    fig, axes = plt.subplots(
        1, count, figsize=(3.3 * count, 3.8), constrained_layout=True, squeeze=False
    )
    try:
        for k, (ax, world) in enumerate(zip(axes[0], worlds, strict=True)):
            _draw(ax, world, None if reachable is None else reachable[k], None)
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path

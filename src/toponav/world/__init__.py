"""Worlds: the ground-truth raster, the paper's five arenas, and map-file loaders."""

from toponav.world.core import World

__all__ = ["World"]

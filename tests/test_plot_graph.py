"""Pictures of the topological graph (three panels; graph over a learned grid)."""

from __future__ import annotations

import numpy as np
from PIL import Image
from tests.maps_catalogue import CATALOGUE

from toponav.frame import GridFrame
from toponav.plot.graph import plot_topology, save_graph_over_grid
from toponav.topology import build_graph


def _topo():
    free = CATALOGUE[4].free  # the room with a pillar
    return build_graph(free, GridFrame(free.shape, 0.1))


def test_three_panel_picture(tmp_path):
    out = plot_topology(_topo(), tmp_path / "g.png", title="room")
    with Image.open(out) as im:
        width, height = im.size
        pixels = np.asarray(im.convert("RGB"))
    assert width > 2 * height  # three panels side by side
    # The graph is drawn: orange edges are present.
    orange = (pixels[..., 0] > 200) & (pixels[..., 1] > 100) & (pixels[..., 1] < 160)
    assert orange.sum() > 100


class _Grid:
    """The two OccupancyGrid masks the explorer picture reads."""

    def __init__(self, free):
        self._free = free

    def free_mask(self):
        return self._free

    def occupied_mask(self):
        return ~self._free


def test_graph_over_a_learned_grid(tmp_path):
    topo = _topo()
    out = save_graph_over_grid(topo, _Grid(topo.free), tmp_path / "over.png")
    assert out.stat().st_size > 5_000

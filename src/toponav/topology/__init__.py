"""Topological graph of an occupancy grid (Szabo, sections 3.1-3.3).

Thinning (Algorithm 1), chaining (Algorithm 2), pruning, Rosin-West / Wall-Danielsson splitting
(Algorithm 3), and graph.json / GraphML input and output.
"""

from toponav.topology.chaining import Chains, chain_skeleton
from toponav.topology.graph import NODE_KINDS, TopoGraph, build_graph
from toponav.topology.io import read_graph_json, write_graph_json, write_graphml
from toponav.topology.thinning import thin, thin_published

__all__ = [
    "NODE_KINDS",
    "Chains",
    "TopoGraph",
    "build_graph",
    "chain_skeleton",
    "read_graph_json",
    "thin",
    "thin_published",
    "write_graph_json",
    "write_graphml",
]

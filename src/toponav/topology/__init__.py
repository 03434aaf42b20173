"""Topological graph of an occupancy grid (Szabo 3.1-3.3).

Thinning, chaining, Rosin-West splitting, pruning.
"""

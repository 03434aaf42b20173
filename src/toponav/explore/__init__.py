"""Explorers: value iteration, topological graph, frontier; and their shared behaviours."""

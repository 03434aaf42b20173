"""toponav: robot exploration on occupancy grids.

A reimplementation and extension of R. Szabo, *Topological Navigation of Simulated
Robots using Occupancy Grid*: a Khepera-like robot with a sonar ring builds a Bayesian
occupancy grid and explores by value iteration, by a topological graph, or by frontiers.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("toponav")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"

__all__ = ["__version__"]

"""Timing helper shared by the benchmark scripts (not a benchmark: ``make bench`` skips it)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any


def median_time_s(fn: Callable[[], Any], repeats: int, *, warm_up: bool = True) -> float:
    """Median wall time of ``repeats`` calls of ``fn``, after one untimed call (``warm_up``:
    numba compiles or loads its cache, and caches fill, outside the timing)."""
    if warm_up:
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)

"""Shared timing helper of the benchmark scripts (imported as ``from _timing import best_of``)."""
from __future__ import annotations

import time
from typing import Callable


def best_of(fn: Callable[[], object], repeat: int, number: int = 1) -> float:
    """Best wall time (s) of one call of ``fn`` over ``repeat`` rounds of ``number`` calls each."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best

"""What the benchmark scripts share: the repository root on ``sys.path`` (so that a script run
as ``python benchmarks/X.py`` imports ``tests.*`` helpers too) and the timing loop."""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def best_and_median(
    fn: Callable[[], object], repeats: int, clock: Callable[[], float] = time.perf_counter
) -> tuple[float, float]:
    """Call ``fn`` ``repeats`` times; the best and the median time of one call [s] by
    ``clock`` (wall time; ``time.thread_time`` for the CPU time of a single-threaded call)."""
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times), statistics.median(times)

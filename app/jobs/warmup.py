"""Warm a worker before its pool processes fork: what a job's first run would otherwise pay.

A fresh Python process pays, on its first job, for importing the analysis and rendering stacks
(plotly's writers and its bundled plotly.js among them) and for loading the compiled numba kernels
from their cache. Celery's prefork pool forks its processes from the worker's main
process, so doing that work once there, before the pool starts, gives every pool process (and
every one that replaces a recycled process) a warm start, shared copy-on-write.

:func:`warm_up` runs a tiny frequency-domain analysis of the paper's quarter-car (a few model
calls) and builds its figures and report. It opens no connection and leaves no thread running
(both would be unsafe to fork), and stays out of the time-domain road table, whose parallel numba
kernel would start numba's thread pool in the parent.
"""

from __future__ import annotations

import copy
import threading
import time

__all__ = ["warm_up", "warm_up_spec"]


def warm_up_spec() -> dict[str, object]:
    """The tiny spec :func:`warm_up` analyses: the paper preset in the frequency domain only, two
    α-levels, a search of 4 points × 3 iterations, no Monte Carlo."""
    from app.contract.presets import load_preset

    doc = copy.deepcopy(load_preset("paper"))
    doc["name"] = "worker-warm-up"
    doc["analysis"] = {"modes": ["spectral"]}
    doc["monte_carlo"] = {"samples": 0}
    doc["alpha_levels"] = [0.0, 1.0]
    optimizer = dict(doc.get("optimizer") or {})
    optimizer.update(points=4, max_iterations=3)
    doc["optimizer"] = optimizer
    return doc


def warm_up() -> float:
    """Import, load and exercise the analysis and rendering code in this process (see the module
    docstring); the seconds it took. Raises RuntimeError if it left a thread running."""
    from app.analysis import run_analysis
    from app.contract.spec import parse_spec
    from app.jobs.artifacts import build_figures_and_report

    start = time.perf_counter()
    threads = set(threading.enumerate())
    result = run_analysis(parse_spec(warm_up_spec()), workers=1)
    build_figures_and_report(result)
    left = [t.name for t in threading.enumerate() if t not in threads and t.is_alive()]
    if left:
        raise RuntimeError(f"the warm-up left threads running: {', '.join(left)}")
    return time.perf_counter() - start

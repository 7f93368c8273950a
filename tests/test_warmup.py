"""The worker's warm-up (app/jobs/warmup.py): it runs the real analysis and rendering code, opens
no connection and leaves no thread behind (it runs before the pool forks), and makes the first
figures of a process cheaper than in a cold one (measured in fresh interpreters)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

from app.contract.spec import parse_spec
from app.jobs.warmup import warm_up_spec

ROOT = Path(__file__).resolve().parents[1]


def test_warm_up_spec_is_a_valid_spectral_spec() -> None:
    spec = parse_spec(warm_up_spec())
    assert list(spec.analysis.modes) == ["spectral"]
    assert spec.monte_carlo.samples == 0


def _fresh(code: str, *args: str) -> Any:
    """The JSON that ``code`` prints last, run in a fresh interpreter (as a worker's main
    process is before it forks)."""
    out = subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


_NO_THREAD_NO_SOCKET = """
import json, socket, threading
from app.jobs.warmup import warm_up
made = []
real = socket.socket.__init__
def counted(self, *a, **k):
    made.append(repr(self))
    real(self, *a, **k)
before = set(threading.enumerate())
socket.socket.__init__ = counted
seconds = warm_up()
socket.socket.__init__ = real
left = [t.name for t in threading.enumerate() if t not in before and t.is_alive()]
print(json.dumps({"seconds": seconds, "threads": left, "sockets": len(made)}))
"""


def test_warm_up_leaves_no_thread_and_no_socket() -> None:
    """In a fresh interpreter, as in a worker's main process before it forks: the warm-up opens
    no socket and leaves no thread running (either would be unsafe to fork)."""
    doc = _fresh(_NO_THREAD_NO_SOCKET)
    assert doc["seconds"] > 0
    assert doc["threads"] == [] and doc["sockets"] == 0, doc


_FIRST_FIGURES = """
import json, sys, time
from app.analysis import run_analysis
from app.contract.spec import parse_spec
from app.jobs.artifacts import build_figures_and_report
from app.jobs.warmup import warm_up, warm_up_spec
doc = warm_up_spec()
doc["alpha_levels"] = [0.0, 0.5, 1.0]
doc["optimizer"]["points"] = 6
doc["outputs"] = ["acceleration", "tire_force"]
if sys.argv[1] == "warm":
    warm_up()
result = run_analysis(parse_spec(doc), workers=1)
before = set(sys.modules)
build_figures_and_report(result)
print(json.dumps(sorted(set(sys.modules) - before)))
"""


def test_the_warm_up_covers_what_a_later_job_s_figures_need() -> None:
    """The point of the warm-up for the figures: what a process's first figures and report
    import (the rendering modules, plotly's writers and its bundled plotly.js). In a fresh
    interpreter, the figures and report of a different spectral result (other α-levels and
    outputs) import nothing that :func:`warm_up` did not; without the warm-up, they import
    the rendering stack."""
    cold = _fresh(_FIRST_FIGURES, "cold")
    warm = _fresh(_FIRST_FIGURES, "warm")
    assert "app.rendering.report" in cold and "plotly.io" in cold, cold
    assert warm == [], warm

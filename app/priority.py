"""The CPU priority of the worker processes: below the API's and Redis's, so that a status read
does not wait behind the numerical work.

One niceness target per process tree: the first :func:`lower_priority` of a tree computes
``current niceness + increment`` (at most 19) and records it in the environment variable
:data:`NICE_ENV`; every later call in that process or in its descendants (forked pool processes,
an exec'd ``celery worker``) only tops the niceness up to that target. So ``fuzzyride worker``
(which lowers itself, then execs Celery) and Celery's pool-process init (which lowers again) end at
``base + increment``, not ``base + 2 x increment``.

Niceness alone does not reach across sessions on a kernel with autogroup scheduling
(``/proc/sys/kernel/sched_autogroup_enabled`` = 1, the default of many distributions' kernels):
CPU time is shared between sessions first, and a process's niceness counts only against the
processes of its own session. ``fuzzyride serve`` and the benchmarks start the worker in a session
of its own, so a worker niced 10 or 19 there still took as much CPU as the API. A worker that
leads its own session therefore also sets the niceness of its session's autogroup
(``/proc/self/autogroup``, :func:`lower_autogroup`); one that does not (``fuzzyride worker``
typed in a terminal) leaves the terminal's session alone.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

__all__ = ["NICE_ENV", "lower_autogroup", "lower_priority", "priority_target"]

log = logging.getLogger(__name__)

NICE_ENV = "FUZZYRIDE_NICE_TARGET"
"""The niceness that the worker processes of this tree run at (set by :func:`lower_priority`)."""

_MAX_NICE = 19

_AUTOGROUP = Path("/proc/self/autogroup")


def priority_target(increment: int, environ: dict[str, str] | None = None) -> int:
    """The niceness a worker of this tree should run at: the recorded target, else the current
    niceness plus ``increment`` (capped at 19). ``increment`` < 0 is refused (raising priority
    needs privileges and is never what a worker wants)."""
    if increment < 0:
        raise ValueError(f"increment must be >= 0, got {increment}")
    env = os.environ if environ is None else environ
    recorded = env.get(NICE_ENV, "").strip()
    if recorded.lstrip("-").isdigit():
        return min(_MAX_NICE, int(recorded))
    return min(_MAX_NICE, os.nice(0) + increment)


def lower_priority(increment: int) -> int:
    """Lower this process's CPU priority to :func:`priority_target` (``increment`` niceness units
    below the tree's base, once per tree) and record the target in ``os.environ`` for the
    descendants. Returns the niceness now in force. Never raises on a refused ``nice``: the
    process then keeps its priority (a warning is logged)."""
    target = priority_target(increment)
    os.environ[NICE_ENV] = str(target)
    current = os.nice(0)
    if current < target:
        try:
            current = os.nice(target - current)
        except OSError as exc:  # pragma: no cover - a sandbox that forbids nice
            log.warning("could not lower the worker's CPU priority: %s", exc)
    lower_autogroup(target)
    return current


def lower_autogroup(target: int) -> int | None:
    """If this process leads its own session, raise the niceness of the session's autogroup to
    ``target`` (never lower it) and return the autogroup's niceness now; ``None`` where there is
    nothing to do: not a session leader, no autogroup (a kernel without it, not Linux), or a
    refused write (logged). Raising an autogroup's niceness needs no privilege."""
    if os.getsid(0) != os.getpid():
        return None
    try:
        current = int(_AUTOGROUP.read_text().split()[-1])  # "/autogroup-123 nice 0"
        if current < target:
            _AUTOGROUP.write_text(str(target))
            current = int(_AUTOGROUP.read_text().split()[-1])
    except (OSError, ValueError, IndexError) as exc:
        if _AUTOGROUP.exists():
            log.warning("could not lower the worker session's CPU priority: %s", exc)
        return None
    return current

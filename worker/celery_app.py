"""The Celery application of the worker, configured from :class:`app.settings.Settings`.

Run a worker with ``fuzzyride worker`` or ``celery -A worker.celery_app:app worker``. The
configuration and its delivery guarantees are :func:`app.jobs.celery_queue.make_celery`'s;
this module builds the worker's app with it, sets up each pool process and starts the reaper of
expired leases in the main process.
"""

from __future__ import annotations

import logging
from typing import Any

from celery import signals

from app.engine.threads import limit_threads
from app.jobs.celery_queue import QUEUE, make_celery
from app.priority import lower_priority
from app.settings import get_settings

__all__ = ["QUEUE", "app", "make_celery"]

log = logging.getLogger(__name__)

# (``worker/__init__.py`` has pinned the thread counts before numpy was imported; each pool
# process pins them again, for the pools its imports loaded since.)

app = make_celery(get_settings(), include=["worker.tasks"])


@signals.worker_ready.connect
def _start_reaper(sender: Any = None, **_: Any) -> None:
    """In the worker's main process: a reaper of expired leases (app.jobs.reaper), so that the
    jobs of a lost node come back even when the API is down. Not in the pool processes."""
    from app.jobs.bootstrap import build_reaper
    from app.jobs.celery_queue import CeleryQueue

    global _reaper
    if _reaper is None:
        _reaper = build_reaper(get_settings(), CeleryQueue(app)).start()


_reaper: Any = None


@signals.worker_init.connect
def _warm_up(sender: Any = None, **_: Any) -> None:
    """In the worker's main process, before the pool forks: :func:`app.jobs.warmup.warm_up`, so
    that no pool process pays the imports, kernel loads and Plotly validators on its first job.
    A failure leaves the worker starting cold. (Celery sets up its logging only after this
    signal: the outcome is logged when the worker is ready.)"""
    global _warm_up_outcome
    if not get_settings().worker_warm_up:
        return
    from app.jobs.warmup import warm_up

    try:
        _warm_up_outcome = f"warmed up in {warm_up():.2f} s before forking the pool"
    except Exception as exc:  # a warm-up must never keep a worker from starting
        _warm_up_outcome = f"the warm-up failed ({exc!r}); the pool processes start cold"


_warm_up_outcome: str | None = None


@signals.worker_ready.connect
def _report_warm_up(sender: Any = None, **_: Any) -> None:
    if _warm_up_outcome is not None:
        log.info("%s", _warm_up_outcome)


@signals.worker_process_init.connect
def _init_process(**_: Any) -> None:
    """In every pool process: lower the priority (the API stays responsive) and one thread."""
    settings = get_settings()
    if settings.worker_nice:
        try:
            lower_priority(settings.worker_nice)  # app.priority: once per process tree
        except OSError:  # pragma: no cover - not permitted: run at normal priority
            log.warning("could not lower the worker's priority")
    limit_threads(1)

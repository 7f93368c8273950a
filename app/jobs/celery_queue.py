"""The Celery adapter of :class:`app.jobs.ports.TaskQueue`, and the Celery configuration.

:func:`make_celery` is the one Celery configuration, used by the API (to send tasks) and by the
worker (``worker.celery_app`` builds its app with it). Tasks are sent by name, so the API never
imports the tasks nor the numerical code. Delivery guarantees, and why each setting is what it is:

- JSON only (``accept_content``): nothing is ever unpickled from the broker.
- ``task_acks_late`` + ``task_reject_on_worker_lost``: a task's message is acknowledged when the
  task returns, so a worker process killed mid-job (SIGKILL, out of memory) puts the job back in
  the queue. The runner's own attempt counter fails the job for good after ``max_attempts``.
- ``worker_prefetch_multiplier = 1``: a worker process holds one job at a time; a waiting job goes
  to the first process that is free, not to one that is busy for minutes.
- soft and hard time limits per task; the Redis ``visibility_timeout`` is longer than the hard
  limit (the settings refuse otherwise), or a long job would be delivered a second time while it
  still runs. When a whole worker dies, its unacknowledged messages come back only after that
  timeout (an hour): the jobs layer does not wait for it. Each running slot holds a lease renewed
  by its worker, and a reaper requeues a slot whose lease expired (:mod:`app.jobs.reaper`,
  ``lease_seconds``); the late redelivery finds the job finished, or running under a live lease,
  and is skipped.
- ``unacked_mutex_expire`` (:data:`UNACKED_MUTEX_EXPIRE_S`): a worker requeues the messages of
  lost workers under a Redis lock; one killed while it holds the lock leaves it behind until the
  lock expires, and no worker requeues anything until then (kombu's default: 5 minutes). A
  requeue holds the lock for milliseconds, so 30 s is ample.
- split jobs are a group of ``fuzzyride.run_part`` tasks; the part that completes the set sends
  ``fuzzyride.merge_job`` (not a chord: a chord's counter would wait for a lost part's original
  message, whereas a reaped part is sent again as a new message).
- ``worker_soft_shutdown_timeout``: on SIGTERM (``REMAP_SIGTERM=SIGQUIT``, as ``fuzzyride worker``
  sets) or Ctrl-C the worker waits that long for its jobs, then stops them and requeues them.
- ``result_expires``: Celery's own results (only the chords of split jobs use them); the jobs'
  results are artifacts in the job store, not in Celery's result backend.
"""

from __future__ import annotations

from collections.abc import Sequence

from celery import Celery

from app.settings import Settings

__all__ = ["MERGE_JOB", "QUEUE", "RUN_JOB", "RUN_PART", "CeleryQueue", "make_celery"]

UNACKED_MUTEX_EXPIRE_S = 30
"""How long a dead worker's requeue lock can block the requeue of lost messages [s] (above)."""

QUEUE = "fuzzyride"
"""The Celery queue of analysis tasks (not ``celery``, to share a Redis with other apps)."""

RUN_JOB = "fuzzyride.run_job"
RUN_PART = "fuzzyride.run_part"
MERGE_JOB = "fuzzyride.merge_job"
"""The task names (``worker.tasks`` registers them)."""


def make_celery(settings: Settings, include: Sequence[str] = ()) -> Celery:
    """A Celery app on the settings' Redis (broker and chord result backend); ``include``: the
    modules of tasks to register (the worker's; a client that only sends by name needs none)."""
    url = settings.resolved_redis_url()
    transport = {
        "visibility_timeout": settings.visibility_timeout_s,
        "socket_timeout": max(settings.redis_socket_timeout_s, 5.0),
        "socket_connect_timeout": max(settings.redis_connect_timeout_s, 2.0),
        "global_keyprefix": f"{settings.key_prefix}:celery:",
        "unacked_restore_interval": settings.unacked_restore_interval_s,
        "unacked_restore_throttle": 1,
        "unacked_mutex_expire": UNACKED_MUTEX_EXPIRE_S,
    }
    celery_app = Celery("fuzzyride", broker=url, backend=url, include=list(include))
    celery_app.conf.update(
        task_serializer="json",
        result_serializer="json",
        accept_content=["json"],
        result_accept_content=["json"],
        task_default_queue=QUEUE,
        task_acks_late=True,
        task_reject_on_worker_lost=True,
        task_acks_on_failure_or_timeout=True,
        worker_prefetch_multiplier=1,
        task_soft_time_limit=settings.soft_time_limit_s,
        task_time_limit=settings.hard_time_limit_s,
        broker_transport_options=transport,
        result_backend_transport_options={"global_keyprefix": transport["global_keyprefix"]},
        result_expires=settings.result_expires_s,
        redis_socket_timeout=max(settings.redis_socket_timeout_s, 5.0),
        redis_socket_connect_timeout=max(settings.redis_connect_timeout_s, 2.0),
        broker_connection_retry_on_startup=True,
        broker_connection_max_retries=None,
        broker_connection_timeout=max(settings.redis_connect_timeout_s, 2.0),
        worker_cancel_long_running_tasks_on_connection_loss=False,
        worker_soft_shutdown_timeout=settings.worker_soft_shutdown_s,
        task_publish_retry=True,
        task_publish_retry_policy={
            "max_retries": 2,
            "interval_start": 0.0,
            "interval_step": 0.2,
            "interval_max": 0.5,
        },
        worker_max_memory_per_child=settings.worker_max_memory_kb,
        worker_send_task_events=False,
        task_send_sent_event=False,
        worker_hijack_root_logger=False,
        worker_redirect_stdouts=False,
    )
    if settings.worker_concurrency:
        celery_app.conf.worker_concurrency = settings.worker_concurrency
    return celery_app


class CeleryQueue:
    """:class:`app.jobs.ports.TaskQueue` on Celery: sends ``fuzzyride.run_job`` by name."""

    def __init__(self, celery_app: Celery) -> None:
        self.celery = celery_app

    @classmethod
    def from_settings(cls, settings: Settings) -> CeleryQueue:
        return cls(make_celery(settings))

    def enqueue(self, job_id: str) -> None:
        self.celery.send_task(RUN_JOB, args=[job_id], ignore_result=True)

    def enqueue_slot(self, job_id: str, slot: str) -> None:
        """``"job"``: ``fuzzyride.run_job``; ``"part:I"``: ``fuzzyride.run_part``; ``"merge"``:
        ``fuzzyride.merge_job``."""
        if slot == "job":
            self.enqueue(job_id)
        elif slot.startswith("part:"):
            self.celery.send_task(RUN_PART, args=[job_id, int(slot[5:])], ignore_result=True)
        elif slot == "merge":
            self.celery.send_task(MERGE_JOB, args=[job_id], ignore_result=True)
        else:
            raise ValueError(f"unknown slot {slot!r}")

    def workers(self, timeout: float = 1.0) -> list[str]:
        """Names of the workers answering a ping (waits up to ``timeout`` for the first)."""
        replies = self.celery.control.ping(timeout=timeout, limit=1) or []
        names: list[str] = []
        for reply in replies:
            names.extend(reply)
        return sorted(names)

"""The reaper: requeues the slots of jobs whose lease expired (their worker node is gone).

A worker holds a lease on each slot it runs (``"job"``, ``"part:3"``, ``"merge"``) and renews it
from a heartbeat thread (:class:`app.jobs.runner.LeaseKeeper`). When a whole node dies (SIGKILL,
container killed, machine gone), nothing renews the lease; the first reaper to see it expired
claims it in one atomic step of the store (:meth:`~app.jobs.ports.JobStore.reap_expired`), which
fences the lost attempt out, and sends the slot again (:meth:`~app.jobs.ports.TaskQueue.
enqueue_slot`). The next start counts one more attempt; past ``max_attempts`` the runner fails
the job for good.

Where it runs: a daemon thread in the API process (:func:`app.jobs.bootstrap.build_service`) and
one in every worker's main process (``worker.celery_app``): the reaper must run even when every
worker has died, and it costs one Redis call per interval. Several reapers are safe together: the
claim is atomic, so one slot is requeued once per expiry.

Timing: a lost slot is requeued at most ``lease_s + interval_s`` after the last renewal (20 s +
5 s by default), and started as soon as a worker process is free.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import KW_ONLY, dataclass, field

from app.jobs.errors import StoreUnavailableError
from app.jobs.ports import JobStore, Reaped, TaskQueue

__all__ = ["Reaper"]

log = logging.getLogger(__name__)


@dataclass(eq=False)
class Reaper:
    """Requeues expired slots every ``interval_s`` seconds (:meth:`start`), or once
    (:meth:`reap_once`)."""

    store: JobStore
    queue: TaskQueue
    _: KW_ONLY
    lease_s: float
    interval_s: float
    grace_s: float = 3600.0
    _unsent: list[Reaped] = field(default_factory=list, init=False, repr=False)
    _stop: threading.Event = field(default_factory=threading.Event, init=False, repr=False)
    _thread: threading.Thread | None = field(default=None, init=False, repr=False)

    def reap_once(self) -> list[Reaped]:
        """Claim the expired leases and requeue their slots; what was requeued.

        A claimed slot waits for its new message for ``grace_s`` (the requeued message may wait
        in the queue behind others: a short grace would requeue it again and again); a requeue
        that fails is retried by this reaper's next pass; if this process dies between the claim
        and the send, the slot is reaped again after ``grace_s`` (the broker's own redelivery
        delay, the visibility timeout, is the same)."""
        reaped = self._unsent + self.store.reap_expired(grace_s=self.grace_s)
        self._unsent = []
        sent: list[Reaped] = []
        for r in reaped:
            try:
                self.queue.enqueue_slot(r.job_id, r.slot)
            except Exception as exc:
                log.warning("could not requeue %s of job %s: %s", r.slot, r.job_id, exc)
                self._unsent.append(r)
                continue
            log.warning(
                "lease of %s of job %s (attempt %d) expired: requeued", r.slot, r.job_id, r.attempt
            )
            sent.append(r)
        return sent

    def _loop(self) -> None:
        while not self._stop.wait(self.interval_s):
            try:
                self.reap_once()
            except StoreUnavailableError as exc:
                log.debug("reaper: store unavailable: %s", exc)
            except Exception:  # never let the thread die
                log.exception("reaper failed")

    def start(self) -> Reaper:
        """Run in a daemon thread until :meth:`stop` (or the process's end)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="fuzzyride-reaper", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None

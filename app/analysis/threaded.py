"""Run analysis parts in threads of this process (the CLI's default for ``--workers N``).

The simulation kernel releases the GIL (``nogil``), so ``N`` threads each running one part with a
one-thread kernel keep ``N`` cores busy, without the cost of processes: no interpreter start-up and
re-import per worker, no pickling of the spec, no encoding and decoding of the parts' envelopes
(they are handed to the merge as live arrays), no manager process for the progress. The results
are those of running the parts one after the other: parts are independent, each builds its own
problem, the kernel gives bitwise the same result for any thread count, and BLAS is held at one
thread for the whole run (a threaded matrix product may sum in another order).
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import TypeVar

from threadpoolctl import threadpool_limits

from app.engine.propagate import Cancelled

__all__ = ["run_parts_in_threads"]

T = TypeVar("T")

_POLL_S = 0.1
"""The interval between two progress reports of the main thread [s]."""


def run_parts_in_threads(
    fns: Sequence[Callable[[Callable[[float, str], None], Callable[[], bool]], T]],
    workers: int,
    report: Callable[[float, str], None],
    should_stop: Callable[[], bool] | None = None,
    background: Sequence[Callable[[], object]] = (),
) -> list[T]:
    """``fns[k](progress, should_stop)`` of every part in ``workers`` threads; results in order.

    ``background`` tasks (e.g. importing a module the caller needs next) are queued after the
    parts: a thread that has no part left runs them while the others finish theirs. They do not
    count in the progress, their results and errors are dropped, and they are not waited for:
    those not started when the last part ends are cancelled, a running one finishes on its own
    (an import the caller then does waits for it, by Python's import lock).

    Each part reports ``progress(fraction, stage)`` from its thread; the calling thread reports
    ``report(mean fraction, last stage)`` every 0.1 s (so ``report`` is only ever called from
    the calling thread). A part must poll ``should_stop`` and raise
    :class:`~app.engine.propagate.Cancelled` when it is true: it is true when the caller's
    ``should_stop()`` is, or once another part has failed. The first failure (or Cancelled) is
    re-raised after every running part has ended.
    """
    n = len(fns)
    fractions = [0.0] * n
    stage = ["starting"]
    abort = threading.Event()

    def stop() -> bool:
        return abort.is_set()

    def runner(k: int) -> T:
        def progress(fraction: float, text: str) -> None:
            fractions[k] = max(fractions[k], float(fraction))
            stage[0] = text

        return fns[k](progress, stop)

    results: dict[int, T] = {}
    error: BaseException | None = None
    with threadpool_limits(limits=1, user_api="blas"):
        pool = ThreadPoolExecutor(max_workers=max(1, workers), thread_name_prefix="part")
        try:
            futures: dict[Future[T], int] = {pool.submit(runner, k): k for k in range(n)}
            for task in background:
                pool.submit(_quietly, task, abort)
            pending = set(futures)
            while pending:
                done, pending = wait(pending, timeout=_POLL_S, return_when=FIRST_COMPLETED)
                for fut in done:
                    k = futures[fut]
                    exc = fut.exception()
                    if exc is None:
                        results[k] = fut.result()
                        fractions[k] = 1.0
                    elif error is None or isinstance(error, Cancelled):
                        error = exc if error is None or not isinstance(exc, Cancelled) else error
                        abort.set()
                if not abort.is_set() and should_stop is not None and should_stop():
                    error = Cancelled("cancelled")
                    abort.set()
                if abort.is_set():
                    for fut in pending:
                        fut.cancel()
                report(sum(fractions) / max(n, 1), stage[0])
        finally:
            if error is not None:
                abort.set()
            # the parts are done (or cancelled and waited for below); background tasks need not be
            pool.shutdown(wait=False, cancel_futures=True)
            for fut in futures:
                if not fut.cancelled():
                    wait([fut])
    if error is not None:
        raise error
    return [results[k] for k in range(n)]


def _quietly(task: Callable[[], object], abort: threading.Event) -> None:
    """Run a background task unless the run was aborted; its errors are not the run's."""
    if abort.is_set():
        return
    with contextlib.suppress(Exception):  # best effort: whoever needs the result redoes it
        task()

"""The whole analysis of a spec: plan the parts, run them (here, in threads or in processes),
merge."""

from __future__ import annotations

import functools
import importlib
import time
from collections.abc import Callable, Sequence
from typing import Literal

from app.analysis.limits import finish_analysis
from app.analysis.part_results import AnyPartResult
from app.analysis.parts import run_part, run_part_from_json
from app.analysis.plan import Part, ProgressCallback, plan_parts
from app.analysis.processes import run_parts_in_processes
from app.analysis.threaded import run_parts_in_threads
from app.contract.results import AnalysisResult
from app.contract.spec import Spec

__all__ = ["Parallelism", "run_analysis"]

_PARTS_SHARE = 0.97
"""Share of the progress bar for the parts; the merge takes the rest."""

_FINISH_MODULES = ("scipy.signal",)
"""Modules the finish step imports on first use when the spec has a time grid (the road
summary's Welch PSD estimate): imported by an idle part thread instead (``prefetch``)."""

Parallelism = Literal["threads", "processes"]
"""How ``workers > 1`` run the parts: threads of this process (default: the kernel releases the
GIL; no start-up, no encoding of the envelopes) or spawned processes."""


def run_analysis(
    spec: Spec,
    *,
    progress: ProgressCallback | None = None,
    should_stop: Callable[[], bool] | None = None,
    workers: int = 1,
    parallelism: Parallelism = "threads",
    prefetch: Sequence[str] = (),
) -> AnalysisResult:
    """The whole analysis: every part (``workers`` at a time, in threads or processes, see
    :data:`Parallelism`), then the merge and the design limits
    (:func:`~app.analysis.limits.finish_analysis`, the same step as the service's). The result
    does not depend on ``workers`` nor ``parallelism`` (bit for bit).

    With threads, a part thread that has no part left imports the modules the finish step
    needs and those named in ``prefetch`` (e.g. the caller's report renderer), while the other
    threads finish their parts: the imports (pure Python, holding the GIL) overlap the
    simulations (which release it) instead of following them.
    """
    start = time.perf_counter()
    parts = plan_parts(spec)
    report = progress or (lambda f, s: None)
    results: list[AnyPartResult]
    modules = [*(_FINISH_MODULES if spec.analysis.time_domain else ()), *prefetch]
    threaded = parallelism == "threads" and workers > 1
    if not threaded and (workers <= 1 or len(parts) <= 1):
        results = []
        for k, part in enumerate(parts):

            def part_progress(f: float, s: str, k: int = k) -> None:
                report(_PARTS_SHARE * (k + f) / len(parts), s)

            results.append(
                run_part(
                    spec,
                    part,
                    progress=part_progress,
                    should_stop=should_stop,
                    encode=False,
                )
            )
    elif threaded:
        # parts in parallel each simulate in one thread; a lone part keeps every kernel thread
        kernel_threads = None if len(parts) == 1 else 1

        def job(
            part: Part,
        ) -> Callable[[ProgressCallback, Callable[[], bool]], AnyPartResult]:
            def fn(prog: ProgressCallback, stop: Callable[[], bool]) -> AnyPartResult:
                return run_part(
                    spec,
                    part,
                    progress=prog,
                    should_stop=stop,
                    threads=kernel_threads,
                    encode=False,
                )

            return fn

        results = run_parts_in_threads(
            [job(p) for p in parts],
            workers,
            lambda f, s: report(_PARTS_SHARE * f, s),
            should_stop,
            background=[functools.partial(importlib.import_module, m) for m in modules],
        )
    else:
        results = run_parts_in_processes(
            run_part_from_json,
            spec.model_dump(mode="json"),
            [p.model_dump(mode="json") for p in parts],
            workers,
            lambda f, s: report(_PARTS_SHARE * f, s),
            should_stop,
        )
    report(_PARTS_SHARE, "merging the parts")
    result = finish_analysis(
        spec,
        results,
        elapsed_s=time.perf_counter() - start,
        progress=lambda f, s: report(_PARTS_SHARE + (1.0 - _PARTS_SHARE) * f, s),
        should_stop=should_stop,
    )
    report(1.0, "done")
    return result

"""``report.html`` of ``fuzzyride run`` from a forked renderer that is ready when the analysis ends.

The report's modules (Plotly, the figure families: ~0.3 s of pure-Python imports) are not needed
until the analysis is done. Imported in this process they hold the GIL against the analysis's
own Python (the searches of a spectral job); imported after it, they wait for it. So with more
than one worker, :meth:`ReportWriter.start` forks a renderer before the analysis starts (before
any thread of the run exists): it imports the report's modules on a core of its own while the
analysis runs, then waits for the result. :meth:`ReportWriter.write` sends it the result
(pickled, through a pipe) and waits for the report to be written. The report is the one
:func:`~app.rendering.report.write_report` writes in this process (the renderer is that function,
with the same ``workers``). Where ``fork`` is missing, with one worker, or when the renderer
fails to deliver, the report is written here.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from app.analysis.forked import frozen_heap

if TYPE_CHECKING:
    from app.contract.results import AnalysisResult

__all__ = ["REPORT_MODULE", "ReportWriter"]

REPORT_MODULE = "app.rendering.report"
"""The module that renders the report."""


class ReportWriter:
    """Writes ``path`` from a result, by a forked renderer when :meth:`start` made one."""

    def __init__(self, path: Path, workers: int) -> None:
        self.path = path
        self.workers = workers
        self._pid: int | None = None
        self._send: int | None = None  # the result goes to the renderer through this fd
        self._status: int | None = None  # and its status comes back through this one
        self._frozen = contextlib.ExitStack()  # the heap's freeze, until close()

    @property
    def forked(self) -> bool:
        """Whether a renderer process is waiting for the result."""
        return self._pid is not None

    @classmethod
    def start(cls, path: Path, workers: int) -> ReportWriter:
        """A writer for ``path``; with ``workers > 1`` and ``os.fork``, its renderer started."""
        writer = cls(path, workers)
        if workers > 1 and hasattr(os, "fork"):
            writer._fork()
        return writer

    def _fork(self) -> None:
        sys.stdout.flush()  # what is buffered here would otherwise be written by the child too
        sys.stderr.flush()
        data_r, data_w = os.pipe()
        status_r, status_w = os.pipe()
        # the heap as it is now out of the garbage collector's scans, in the renderer for good:
        # a collection would write to every object and so copy the memory shared with it
        self._frozen.enter_context(frozen_heap())
        pid = os.fork()
        if pid == 0:  # the renderer
            os.close(data_w)
            os.close(status_r)
            _render(data_r, status_w, self.path, self.workers)  # never returns
        os.close(data_r)
        os.close(status_w)
        self._pid, self._send, self._status = pid, data_w, status_r

    def write(self, result: AnalysisResult) -> Path:
        """Write the report of ``result``: by the renderer (waiting for it), else here."""
        if self._pid is not None and self._send is not None and self._status is not None:
            status = b""
            try:
                with os.fdopen(self._send, "wb") as sink:
                    self._send = None
                    pickle.dump(result, sink, protocol=pickle.HIGHEST_PROTOCOL)
                with os.fdopen(self._status, "rb") as source:
                    self._status = None
                    status = source.read()
            except OSError:  # the renderer is gone: render here
                status = b""
            self._reap()
            if status == b"ok":
                return self.path
            if status:
                raise RuntimeError(status.decode("utf-8", "replace"))
        from app.rendering.report import write_report

        return write_report(result, self.path, workers=self.workers)

    def close(self) -> None:
        """End the renderer if it still waits (the analysis failed or was interrupted)."""
        for fd in (self._send, self._status):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._send = self._status = None
        if self._pid is not None:
            with contextlib.suppress(OSError):
                os.kill(self._pid, 9)
            self._reap()
        self._frozen.close()

    def _reap(self) -> None:
        if self._pid is not None:
            with contextlib.suppress(ChildProcessError):
                os.waitpid(self._pid, 0)
            self._pid = None


def _render(data_r: int, status_w: int, path: Path, workers: int) -> None:
    """The renderer: import the report's modules, wait for the result, write the report, send
    ``ok`` (or the error's text) and leave without the interpreter's teardown."""
    code = 1
    try:
        warnings.simplefilter("ignore")  # nothing of the renderer's goes to the terminal
        try:
            from app.rendering.report import write_report

            with os.fdopen(data_r, "rb") as source:
                raw = source.read()
            if not raw:  # the parent closed the pipe without a result
                return
            write_report(pickle.loads(raw), path, workers=workers)
            message = b"ok"
            code = 0
        except BaseException as exc:
            message = f"writing the report failed: {type(exc).__name__}: {exc}".encode()
        with contextlib.suppress(OSError):
            os.write(status_w, message)
    finally:
        os._exit(code)

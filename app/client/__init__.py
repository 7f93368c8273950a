"""The Python client of the fuzzyride service: :class:`Client`, :class:`Job` and the errors.

``Client(base_url, token=None, timeout=30.0)``: ``submit(spec) -> Job`` (a dict, a path or
``"preset:NAME"``), ``estimate(spec)``, ``jobs()``, ``job(id)``; ``Job.status()``,
``Job.wait(timeout=None, progress=True)``, ``Job.result() -> AnalysisResult``,
``Job.figure(name) -> dict``, ``Job.report() -> str``, ``Job.cancel()``. The errors are those of
:mod:`app.client.errors` (every name in its ``__all__``), re-exported here.
"""

from app.client import errors
from app.client.client import API, Client, Job, SpecSource, read_spec_file
from app.client.errors import *  # noqa: F403 (the names of errors.__all__)

__all__ = ["API", "Client", "Job", "SpecSource", "read_spec_file", *errors.__all__]

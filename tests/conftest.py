"""The lanes of the suite, and the fixtures shared by all of them.

Lanes: plain ``pytest`` runs the unit lane (``pyproject.toml`` deselects the ``integration``,
``browser`` and ``containers`` marks; ``-m integration`` and so on select a lane). Run with no
test paths (``pytest``, ``pytest -k x``, ``pytest -m integration``), the lane is spread over
the cores by pytest-xdist (``-n auto --dist loadfile``: a test file stays in one process, so its
module fixtures are made once); run with paths (``pytest tests/test_x.py -x``), it runs in this
process as usual, since starting the xdist workers costs more than one file takes. ``-n N`` (or
``-n 0``) on the command line always wins.

``redis_server``: one redis-server of the session's own (a free loopback port, a temporary
folder), started the first time a test asks for it and stopped at the end; the machine's own Redis
(127.0.0.1:6379) is never touched. Under pytest-xdist each worker process has its own session, so
its own server. The unit lane never asks for it: the store contract suite's Redis cases are
marked ``integration``.

``redis_url``, ``redis_prefix``: that server's URL, and a fresh key prefix on it for a test module
(its keys deleted afterwards), for the unit tests of the API on the Redis store. The machine's own
Redis is shared with whatever else runs there, so a test on it would wait behind that.

``small_analysis``: ``run_analysis`` of ``tests.factories.small_job_spec()`` on one process, the
reference result that several unit tests of the jobs layer compare a service's result with; it is
computed once per session instead of once per test.

``ride_kernel_compiled``: the nonlinear ride kernel compiled (or loaded from numba's cache)
once per checkout (tests/warm_ride_kernel.py): its compile takes some 110 s of one core, and two
xdist workers reaching ride tests at once would each compile it; under its lock the second
waits and loads what the first compiled.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from typing import Any

import pytest

from tests.factories import small_job_spec


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """Spread a run of the whole lane over the cores (see the module's docstring). Runs before
    pytest-xdist's own ``pytest_cmdline_main``, which turns ``auto`` into a number of workers."""
    whole_lane = config.args_source == pytest.Config.ArgsSource.TESTPATHS
    worker = hasattr(config, "workerinput")
    option = config.option
    if whole_lane and not worker and getattr(option, "numprocesses", 0) is None:
        option.numprocesses = "auto"
        if option.dist == "no":
            option.dist = "loadfile"


@pytest.fixture(scope="session")
def redis_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    from tests.integration.support import RedisServer

    server = RedisServer(tmp_path_factory.mktemp("redis")).start()
    yield server
    server.stop()


@pytest.fixture(scope="session")
def redis_url(redis_server: Any) -> str:
    return str(redis_server.url)


@pytest.fixture(scope="module")
def redis_prefix(redis_server: Any) -> Iterator[str]:
    """A fresh key prefix ("fuzzyride-test-<12 hex>") on the session's Redis; every key under it
    is deleted after the module."""
    prefix = f"fuzzyride-test-{uuid.uuid4().hex[:12]}"
    yield prefix
    client = redis_server.client()
    keys = list(client.scan_iter(match=f"{prefix}:*", count=1000))
    if keys:
        client.delete(*keys)
    client.close()


@pytest.fixture(scope="session")
def small_analysis() -> dict[str, Any]:
    """The JSON document of ``run_analysis`` of the small job spec (``workers=1``). Read only:
    every test that uses it gets the same object."""
    from app.analysis import run_analysis
    from app.contract.spec import parse_spec

    doc: dict[str, Any] = run_analysis(parse_spec(small_job_spec()), workers=1).model_dump(
        mode="json"
    )
    return doc


@pytest.fixture(scope="session")
def ride_kernel_compiled() -> None:
    """The nonlinear ride kernel ready in this process (module docstring)."""
    from tests.warm_ride_kernel import ride_kernel_ready

    ride_kernel_ready()

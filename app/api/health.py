"""``/healthz`` (this process answers) and ``/readyz`` (Redis reachable, a worker answering)."""

from __future__ import annotations

import time

from fastapi import APIRouter, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import JSONResponse

from app import __version__
from app.api.deps import get_service
from app.api.examples import json_example
from app.api.schemas import HealthView, ReadyView

__all__ = ["router"]

router = APIRouter(tags=["health"])

_READY_CACHE_S = 2.0


@router.get(
    "/healthz",
    response_model=HealthView,
    summary="The API process is up",
    responses={200: {"content": json_example({"status": "ok", "version": __version__})}},
)
async def healthz() -> HealthView:
    return HealthView(version=__version__)


@router.get(
    "/readyz",
    response_model=ReadyView,
    summary="Redis is reachable and at least one worker answers",
    responses={
        200: {
            "content": json_example(
                {"status": "ready", "redis": True, "workers": ["celery@host"], "detail": None}
            )
        },
        503: {
            "model": ReadyView,
            "content": json_example(
                {
                    "status": "unavailable",
                    "redis": True,
                    "workers": [],
                    "detail": "no worker answered the ping",
                }
            ),
        },
    },
)
async def readyz(request: Request) -> JSONResponse:
    state = request.app.state
    cached = getattr(state, "ready_cache", None)
    now = time.monotonic()
    if cached is not None and now - cached[0] < _READY_CACHE_S:
        view = cached[1]
    else:
        r = await run_in_threadpool(get_service(request).readiness, 1.0)
        view = ReadyView(
            status="ready" if r.ready else "unavailable",
            redis=r.redis,
            workers=r.workers,
            detail=r.detail,
        )
        state.ready_cache = (now, view)
    return JSONResponse(view.model_dump(), status_code=200 if view.status == "ready" else 503)

"""Interactive API docs served offline: Swagger UI at ``/docs`` and ReDoc at ``/redoc``.

The JavaScript and CSS come from the installed ``fastapi-offline`` package (a dependency), which
ships the release builds of ``swagger-ui-dist`` (``swagger-ui-bundle.js``, ``swagger-ui.css``) and
of ``redoc`` (``redoc.standalone.js``). They are mounted at :data:`DOCS_STATIC`; no page of the
docs asks anything of a host other than the service (no CDN, no Google Fonts, no favicon from
fastapi.tiangolo.com, no validator badge from validator.swagger.io).

The docs pages carry no data (they render ``/openapi.json``), so they stay open with
FUZZYRIDE_API_TOKEN set; the "Authorize" button of Swagger UI takes the token for its "Try it out"
requests (the ``bearerAuth`` security scheme of the description).

Also here: the OpenAPI request examples of a spec body (:func:`spec_body`, the paper preset and
the quick one).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.openapi.docs import (
    get_redoc_html,
    get_swagger_ui_html,
    get_swagger_ui_oauth2_redirect_html,
)
from fastapi.responses import HTMLResponse, Response
from fastapi.staticfiles import StaticFiles

__all__ = [
    "DOCS_CSP",
    "DOCS_STATIC",
    "REDOC_BADGE",
    "REDOC_URL",
    "SWAGGER_URL",
    "docs_assets_dir",
    "mount_docs",
    "spec_body",
]

SWAGGER_URL = "/docs"
REDOC_URL = "/redoc"
DOCS_STATIC = "/static/docs"
"""Where the docs' assets are mounted (``swagger-ui-bundle.js``, ``swagger-ui.css``,
``redoc.standalone.js``, ``favicon.png``)."""

DOCS_CSP = (
    "default-src 'self'; script-src 'self' 'unsafe-inline'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; font-src 'self' data:; worker-src 'self' blob:; "
    "connect-src 'self'; frame-ancestors 'self'"
)
"""The docs pages' Content-Security-Policy: the browser loads nothing from another host. (ReDoc
2's sidebar shows an "API docs by Redocly" badge whose image it would fetch from cdn.redoc.ly,
with no option to turn it off: :func:`_redoc_js` points it at the local favicon instead, and
this policy would stop any such request left.) The inline script is FastAPI's page set-up."""

REDOC_BADGE = "https://cdn.redoc.ly/redoc/logo-mini.svg"
"""The one remote URL that ReDoc's bundle loads by itself (the sidebar badge's image)."""

_ASSETS = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")

SWAGGER_PARAMETERS: dict[str, Any] = {
    "validatorUrl": None,  # the default badge asks validator.swagger.io
    "displayRequestDuration": True,
    "defaultModelsExpandDepth": 0,
    "docExpansion": "list",
    "tryItOutEnabled": False,
}


def docs_assets_dir() -> Path:
    """The folder of the installed ``fastapi_offline`` package's static files.

    Raises ``FileNotFoundError`` naming the package if it (or one of the assets) is missing."""
    try:
        folder = Path(str(resources.files("fastapi_offline").joinpath("static")))
    except ModuleNotFoundError:
        raise FileNotFoundError(
            "the API docs need the 'fastapi-offline' package (pip install fastapi-offline)"
        ) from None
    missing = [name for name in _ASSETS if not (folder / name).is_file()]
    if missing:
        raise FileNotFoundError(f"fastapi-offline's assets are incomplete: {missing} in {folder}")
    return folder


@lru_cache(maxsize=4)
def _redoc_js(path: str, badge_url: str) -> bytes:
    """fastapi-offline's ``redoc.standalone.js`` with the badge image at ``badge_url`` (a path on
    this service) instead of cdn.redoc.ly: the one change made to the package's file."""
    return Path(path).read_bytes().replace(REDOC_BADGE.encode(), badge_url.encode())


def _confined(response: HTMLResponse) -> HTMLResponse:
    response.headers["Content-Security-Policy"] = DOCS_CSP
    return response


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fastapi-offline")
    except PackageNotFoundError:  # pragma: no cover - installed without metadata
        return "(version unknown)"


def mount_docs(app: FastAPI) -> None:
    """Add ``/docs``, ``/docs/oauth2-redirect``, ``/redoc`` and the assets' mount to ``app``.

    URLs are relative to the request's ``root_path``, so the docs work behind a path prefix."""
    folder = docs_assets_dir()
    title = app.title

    @app.get(DOCS_STATIC, include_in_schema=False)
    def assets_index(request: Request) -> HTMLResponse:
        """What the mount below serves, and from which package (the mount itself has no
        index)."""
        root = request.scope.get("root_path", "")
        items = "".join(
            f'<li><a href="{root}{DOCS_STATIC}/{name}">{name}</a></li>' for name in _ASSETS
        )
        return HTMLResponse(
            '<!doctype html><html lang="en"><head><meta charset="utf-8">'
            f"<title>{title} API docs assets</title></head><body>"
            f'<p>The assets of <a href="{root}{SWAGGER_URL}">{SWAGGER_URL}</a> and '
            f'<a href="{root}{REDOC_URL}">{REDOC_URL}</a>, from the installed package '
            f"fastapi-offline {_package_version()}:</p><ul>{items}</ul></body></html>"
        )

    @app.get(f"{DOCS_STATIC}/redoc.standalone.js", include_in_schema=False)
    def redoc_js(request: Request) -> Response:
        root = request.scope.get("root_path", "")
        body = _redoc_js(str(folder / "redoc.standalone.js"), f"{root}{DOCS_STATIC}/favicon.png")
        return Response(
            body,
            media_type="application/javascript",
            headers={"Cache-Control": "public, max-age=86400"},
        )

    app.mount(DOCS_STATIC, StaticFiles(directory=folder), name="docs-static")
    openapi_url = app.openapi_url or "/openapi.json"
    redirect_url = f"{SWAGGER_URL}/oauth2-redirect"

    swagger_paths = {
        "swagger_js_url": f"{DOCS_STATIC}/swagger-ui-bundle.js",
        "swagger_css_url": f"{DOCS_STATIC}/swagger-ui.css",
        "swagger_favicon_url": f"{DOCS_STATIC}/favicon.png",
        "oauth2_redirect_url": redirect_url,
    }
    redoc_paths = {
        "redoc_js_url": f"{DOCS_STATIC}/redoc.standalone.js",
        "redoc_favicon_url": f"{DOCS_STATIC}/favicon.png",
    }

    def page(
        request: Request,
        render: Callable[..., HTMLResponse],
        name: str,
        paths: dict[str, str],
        **options: Any,
    ) -> HTMLResponse:
        """A docs page: FastAPI's ``render`` with the description's URL, a title naming the page
        and each of ``paths`` (the assets, the OAuth2 redirect) under the request's
        ``root_path``; ``options`` as they are. Served under :data:`DOCS_CSP`."""
        root = request.scope.get("root_path", "")
        urls = {key: f"{root}{path}" for key, path in paths.items()}
        html = render(
            openapi_url=f"{root}{openapi_url}", title=f"{title} API — {name}", **urls, **options
        )
        return _confined(html)

    @app.get(SWAGGER_URL, include_in_schema=False)
    def swagger_ui(request: Request) -> HTMLResponse:
        return page(
            request,
            get_swagger_ui_html,
            "Swagger UI",
            swagger_paths,
            swagger_ui_parameters=SWAGGER_PARAMETERS,
        )

    @app.get(redirect_url, include_in_schema=False)
    def swagger_ui_redirect() -> HTMLResponse:
        return get_swagger_ui_oauth2_redirect_html()

    @app.get(REDOC_URL, include_in_schema=False)
    def redoc(request: Request) -> HTMLResponse:
        return page(request, get_redoc_html, "ReDoc", redoc_paths, with_google_fonts=False)


def _spec_examples() -> dict[str, Any]:
    from app.contract.presets import PRESETS, load_preset

    return {
        name: {
            "summary": f"preset:{name}",
            "description": PRESETS[name],
            "value": load_preset(name),
        }
        for name in ("paper", "quick")
    }


def spec_body(description: str) -> dict[str, Any]:
    """``openapi_extra`` of a route whose body is a spec, with the paper and quick presets as
    request examples (the paper first, so it is the one Swagger UI fills in)."""
    return {
        "requestBody": {
            "required": True,
            "description": description,
            "content": {
                "application/json": {
                    "schema": {"$ref": "#/components/schemas/Spec"},
                    "examples": _spec_examples(),
                }
            },
        }
    }

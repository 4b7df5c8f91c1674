"""App factory: ``create_app(settings)`` wires the store, the engine and the routes.

The lifespan opens the database (creating tables), creates the local user when keys are
not required, starts the job engine (LocalCluster or the configured scheduler) and, at
shutdown, marks the jobs it held ``interrupted`` so the next start re-queues them.
Run exactly one API process per database in embedded mode (each would start a cluster).
"""
from __future__ import annotations

from pathlib import Path

import asyncio
import logging
from contextlib import asynccontextmanager
from typing import Optional

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.types import ASGIApp, Receive, Scope, Send

import solvers

from .api.errors import RequestError, clean_errors
from .api.routes import jobs, measurements, meta
from .core.offload import Offload
from .core.settings import Settings
from .jobs.pool import make_engine
from .jobs.store import Store

log = logging.getLogger("trackvib")


class BodyLimit:
    """Refuse a request whose body exceeds its route's limit before anything parses it (413).

    Every route has a limit: uploads (``/api/v1/measurements``) ``upload_limit`` plus room for
    the multipart headers, everything else ``body_limit``. A Content-Length over the limit is
    refused at once; a body without one is counted as it streams and cut off when it passes.
    """

    def __init__(self, app: ASGIApp, body_limit: int, upload_limit: int, upload_prefix: str = "/api/v1/measurements"):
        self.app, self.body_limit, self.upload_limit, self.prefix = app, body_limit, upload_limit, upload_prefix
        self.slack = 64 * 1024  # multipart headers and form fields

    def limit_of(self, scope: Scope) -> tuple[int, str, str]:
        if scope["method"] == "POST" and scope["path"].startswith(self.prefix):
            return self.upload_limit + self.slack, "file: the upload", f"{self.upload_limit} bytes (TRACKVIB_UPLOAD_LIMIT)"
        return self.body_limit, "body: the request body", f"{self.body_limit} bytes (TRACKVIB_BODY_LIMIT)"

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        limit, what, stated = self.limit_of(scope)
        headers = dict(scope.get("headers") or [])
        cl = headers.get(b"content-length")
        if cl is not None and cl.isdigit() and int(cl) > limit:
            return await self._refuse(send, int(cl), what, stated)
        seen, too_large, refused = 0, False, False

        async def counting() -> dict:
            nonlocal seen, too_large
            if too_large:
                return {"type": "http.request", "body": b"", "more_body": False}
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > limit:  # stop reading: the app sees a truncated body and fails
                    too_large = True
                    return {"type": "http.request", "body": b"", "more_body": False}
            return msg

        async def guarded(msg: dict) -> None:
            nonlocal refused
            if not too_large:
                return await send(msg)
            if not refused:  # whatever the app answers to the truncated body becomes 413
                refused = True
                await self._refuse(send, seen, what, stated)

        await self.app(scope, counting, guarded)

    async def _refuse(self, send: Send, n: int, what: str, stated: str) -> None:
        resp = JSONResponse({"detail": f"{what} (at least {n} bytes) exceeds the size limit of {stated}"},
                            status_code=413)
        await resp({"type": "http"}, None, send)


#: Kept for callers of the earlier name (the upload-only limit).
UploadLimit = BodyLimit

LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1", "[::1]")
STATE_CHANGING = ("POST", "PUT", "PATCH", "DELETE")


def _host_of(value: str) -> str:
    """Host name of a Host header or an Origin's authority, without port, lower case."""
    v = value.strip().lower()
    if "://" in v:
        v = v.split("://", 1)[1]
    v = v.split("/", 1)[0]
    if v.startswith("["):
        return v[: v.find("]") + 1] if "]" in v else v
    return v.rsplit(":", 1)[0] if v.count(":") == 1 else v


class HostGuard:
    """DNS-rebinding and CSRF guard (see docs/architecture.md, Security).

    * Host allow-list: key-less loopback mode answers only to ``localhost``, ``127.0.0.1``,
      ``[::1]`` and ``TRACKVIB_ALLOWED_HOSTS`` (a rebinding page's requests carry its own
      host name); with keys required, only the allowed hosts when any are set. 400 otherwise.
    * Origin check: a state-changing request (POST, PUT, PATCH, DELETE) that a browser sends
      from another site carries an ``Origin`` (or ``Sec-Fetch-Site: cross-site``); in key-less
      mode it is refused with 403 unless the origin's host is allowed. Clients that are not
      browsers send neither header and pass. With keys required there is nothing to forge
      (keys travel in headers a cross-site form cannot set), so only the host list applies.
    """

    def __init__(self, app: ASGIApp, keys_required: bool, allowed_hosts: list[str]):
        self.app, self.keys_required = app, keys_required
        extra = [_host_of(h) for h in allowed_hosts if h.strip()]
        self.hosts = None if (keys_required and not extra) else set(extra) | (set() if keys_required else set(LOOPBACK_HOSTS))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers") or []}
        if self.hosts is not None:
            host = _host_of(headers.get("host", ""))
            if host not in self.hosts:
                return await self._refuse(scope, receive, send, 400, f"host: {host or '(none)'!r} is not a name this "
                                          "server answers to (TRACKVIB_ALLOWED_HOSTS)")
        if not self.keys_required and scope.get("method") in STATE_CHANGING:
            origin = headers.get("origin")
            site = headers.get("sec-fetch-site", "")
            if origin is not None and (origin == "null" or _host_of(origin) not in (self.hosts or ())):
                return await self._refuse(scope, receive, send, 403, f"origin: requests from {origin!r} may not change "
                                          "this server's state (cross-site request refused)")
            if origin is None and site == "cross-site":
                return await self._refuse(scope, receive, send, 403, "origin: cross-site request refused")
        await self.app(scope, receive, send)

    async def _refuse(self, scope, receive, send, status: int, detail: str) -> None:
        await JSONResponse({"detail": detail}, status_code=status)(scope, receive, send)


#: Where the Swagger UI and ReDoc assets are served (from the installed fastapi-offline package).
DOCS_ASSETS = "/vendor/docs"


def install_docs(app: FastAPI) -> None:
    """``/docs`` (Swagger UI) and ``/redoc`` with their scripts from the installed package.

    FastAPI's default pages load their JavaScript and CSS from a CDN, so they stay blank on a
    machine without internet; the ``fastapi-offline`` package ships the same files (Swagger UI
    and ReDoc, Apache-2.0/MIT), and only its ``static`` folder is used here. ReDoc's Google
    fonts are left out for the same reason (it falls back to the browser's fonts).
    """
    import fastapi_offline
    from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html, get_swagger_ui_oauth2_redirect_html
    from fastapi.staticfiles import StaticFiles

    assets = Path(fastapi_offline.__file__).parent / "static"
    app.mount(DOCS_ASSETS, StaticFiles(directory=assets), name="docs-assets")
    oauth2 = app.swagger_ui_oauth2_redirect_url

    @app.get("/docs", include_in_schema=False)
    def _swagger(request: Request):
        root = request.scope.get("root_path", "")
        return get_swagger_ui_html(openapi_url=f"{root}{app.openapi_url}", title=f"{app.title} API",
                                   oauth2_redirect_url=f"{root}{oauth2}",
                                   swagger_js_url=f"{root}{DOCS_ASSETS}/swagger-ui-bundle.js",
                                   swagger_css_url=f"{root}{DOCS_ASSETS}/swagger-ui.css",
                                   swagger_favicon_url=f"{root}{DOCS_ASSETS}/favicon.png",
                                   swagger_ui_parameters={"persistAuthorization": True})

    @app.get(oauth2, include_in_schema=False)
    def _oauth2_redirect():
        return get_swagger_ui_oauth2_redirect_html()

    @app.get("/redoc", include_in_schema=False)
    def _redoc(request: Request):
        root = request.scope.get("root_path", "")
        return get_redoc_html(openapi_url=f"{root}{app.openapi_url}", title=f"{app.title} API",
                              redoc_js_url=f"{root}{DOCS_ASSETS}/redoc.standalone.js",
                              redoc_favicon_url=f"{root}{DOCS_ASSETS}/favicon.png", with_google_fonts=False)


def create_app(settings: Optional[Settings] = None, *, start_engine: bool = True) -> FastAPI:
    settings = settings or Settings()
    # the analysis plug-ins join the Scenario contract here too, so /api/v1/schema (the
    # browser's forms), /api/v1/metrics and the OpenAPI document show their kinds
    from solvers.run import load_plugins
    load_plugins(settings.analysis_modules, builtin=False)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = Store(settings.database_url)
        app.state.store = store
        app.state.local_user = store.ensure_user(settings.local_user) if not settings.keys_required else None
        engine = make_engine(settings, store)
        engine.notifier.bind(asyncio.get_running_loop())
        if settings.embedded:  # the workers are on this host: they can tell the waiters directly
            await engine.notifier.listen()
        app.state.engine = engine
        offload = Offload(settings.request_workers, settings.request_memory_limit, settings.request_timeout,
                          settings.analysis_modules)
        app.state.offload = offload
        if start_engine:
            await asyncio.to_thread(engine.start)
        # then the request processes import in the background (a request before that waits
        # for them); after the engine, so they do not compete with the cluster's start
        warm = asyncio.get_running_loop().run_in_executor(None, offload.start)
        try:
            yield
        finally:
            offload.stop()
            warm.cancel()
            await asyncio.to_thread(engine.stop)
            engine.notifier.close()

    app = FastAPI(title="TrackVib", version=solvers.__version__, lifespan=lifespan, docs_url=None, redoc_url=None,
                  description="Railway track-vibration assessment: scenarios in, jobs on worker processes (embedded) or a Dask cluster, results as files.")
    app.state.settings = settings
    app.state.engine = None
    app.include_router(meta.router)
    app.include_router(jobs.router)
    app.include_router(measurements.router)

    @app.exception_handler(ValueError)
    async def _value_error(request: Request, exc: ValueError):  # errors users can cause
        return JSONResponse({"detail": str(exc)[:2000]}, status_code=422)

    @app.exception_handler(RequestError)
    async def _request_error(request: Request, exc: RequestError):
        return JSONResponse({"detail": exc.detail}, status_code=exc.status, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError):
        """FastAPI's 422 without the rejected input echoed back (it can be the whole body)."""
        return JSONResponse({"detail": clean_errors(exc.errors())}, status_code=422)

    app.add_middleware(BodyLimit, body_limit=settings.body_limit, upload_limit=settings.upload_limit)
    app.add_middleware(HostGuard, keys_required=settings.keys_required, allowed_hosts=settings.allowed_hosts)
    from .api.openapi import install as install_openapi
    install_openapi(app, settings)

    install_docs(app)

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def _plotly_js():
        """plotly.js from the installed Python plotly package: no CDN, no build step."""
        import plotly
        from fastapi.responses import FileResponse
        return FileResponse(Path(plotly.__file__).parent / "package_data" / "plotly.min.js",
                            media_type="application/javascript",
                            headers={"Cache-Control": "public, max-age=86400"})

    static = settings.static_dir()
    if static is not None:
        from fastapi.staticfiles import StaticFiles
        app.mount("/", StaticFiles(directory=static, html=True), name="frontend")
    return app

"""The FastAPI application: ``create_app(settings)``, and ``app`` built from the environment.

Importing this module has no side effects on disk: the database is created,
migrated and filled with the open suite in the lifespan, when the server
starts (or before it, by ``fitref serve``).
"""
from __future__ import annotations

import json
import logging

import anyio
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException

from reference.errors import FitrefError, InputError, NotFoundError

from . import __version__
from .config import Settings, get_settings
from .db import init_database, make_engine, register_signing_key, secret_key, session_factory
from .errors import BodyTooLarge, ServiceError
from .security import SecurityMiddleware
from .services.jobs import Jobs
from .services.scoring_pool import ScoringPool

__all__ = ["create_app", "app"]

log = logging.getLogger("fitref.service")

_HTTP_KINDS = {400: "BadRequest", 401: "AuthenticationRequired", 403: "Forbidden", 404: "NotFound",
               405: "MethodNotAllowed", 406: "NotAcceptable", 413: "BodyTooLarge", 415: "UnsupportedMediaType"}


def _error(status: int, kind: str, detail: str, headers=None, request: Request | None = None):
    if request is not None and not request.url.path.startswith("/v1") and "text/html" in request.headers.get("accept", ""):
        from .web.templating import templates

        title = {404: "Not found", 403: "Not yours to see", 401: "API key needed"}.get(status, "Something is wrong")
        return templates.TemplateResponse(request, "error.html", {"title": title, "detail": detail},
                                          status_code=status, headers=headers)
    return JSONResponse({"error": kind, "detail": detail}, status_code=status, headers=headers)


def _loc(loc) -> str:
    parts = [str(p) for p in loc if p not in ("body", "query", "path", "header")]
    where = loc[0] if loc and loc[0] in ("body", "query", "path", "header") else "body"
    text = ""
    for p in parts:
        text += f"[{p}]" if p.isdigit() else (f".{p}" if text else p)
    return f"{where} field {text!r}" if text else f"the request {where}"


_MISMATCH = {"list_type", "model_type", "model_attributes_type", "dict_type"}


def _is_tag(part) -> bool:
    return isinstance(part, str) and (part[:1].isupper() or part.startswith("list["))


def _untagged(errors):
    """For a body that is a union (one item or a list), keep the branch that matches the input's shape."""
    groups: dict = {}
    for e in errors:
        loc = tuple(e.get("loc", ()))
        if len(loc) >= 2 and loc[0] == "body" and _is_tag(loc[1]):
            groups.setdefault(loc[1], []).append({**e, "loc": (loc[0],) + loc[2:]})
        else:
            groups.setdefault(None, []).append(e)
    if len(groups) == 1:
        return next(iter(groups.values()))
    for errs in groups.values():
        if not any(len(e["loc"]) == 1 and e.get("type") in _MISMATCH for e in errs):
            return errs
    return next(iter(groups.values()))


def validation_sentence(errors) -> tuple[int, str, str]:
    """Status, kind and one sentence for pydantic's list of validation errors."""
    errors = _untagged(list(errors)) or list(errors)
    first = errors[0]
    if first.get("type") == "json_invalid":
        ctx = first.get("ctx") or {}
        return 400, "MalformedJSON", f"the request body is not valid JSON ({ctx.get('error', 'parse error')})"
    if first.get("type") == "missing" and tuple(first.get("loc", ())) == ("body",):
        return 422, "ValidationFailed", "the request needs a JSON body"
    msg = first.get("msg", "invalid value").rstrip(".")
    more = len(errors) - 1
    tail = f" (and {more} more problem{'s' if more > 1 else ''})" if more else ""
    return 422, "ValidationFailed", f"{_loc(first.get('loc', ()))} is invalid: {msg}{tail}"


class BodyLimitMiddleware:
    """Refuse a request body above its route's limit with 413, before any route reads, parses or validates it.

    ``limits_getter()`` returns ``(per_route, default)``: a dict from (method,
    path) to bytes, and the limit of every other route.  An honest
    ``Content-Length`` above the limit is refused without reading a byte; a
    body without one (chunked) or whose header understates it is counted as
    it arrives and refused as soon as it passes the limit, so at most
    ``limit`` bytes of a request are ever held.
    """

    def __init__(self, app, limits_getter):
        self.app = app
        self.limits_getter = limits_getter

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        per_route, default = self.limits_getter()
        method, path = scope.get("method", "GET"), scope.get("path", "")
        limit = per_route.get((method, path.rstrip("/") or "/"), default)
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > limit:
                    return await self._reject(scope, receive, send, limit, method, path)
        chunks, size, more = [], 0, True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                return await self._reject(scope, receive, send, limit, method, path)
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        del chunks
        sent = False

        async def replay():
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        return await self.app(scope, replay, send)

    async def _reject(self, scope, receive, send, limit, method, path):
        err = BodyTooLarge(f"the request body is larger than the {limit} bytes {method} {path} accepts")
        resp = _error(err.status_code, err.kind, err.message, headers={"Connection": "close"})
        await resp(scope, receive, send)


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the application for ``settings`` (default: from the environment)."""

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        s = app.state.settings
        engine = init_database(s) if s.auto_migrate else make_engine(s)
        app.state.engine = engine
        app.state.sessionmaker = session_factory(engine)
        app.state.secret_key = secret_key(s)
        app.state.signing_key_id = register_signing_key(engine, s).key_id
        app.state.jobs = Jobs(s)
        app.state.fit_pool = app.state.jobs.pool     # the fit worker processes of this server's queue drain
        if s.queue_in_process:
            app.state.jobs.start_draining(s.fit_concurrency)
        app.state.scoring_pool = ScoringPool(s.scoring_workers) if s.scoring_workers > 0 else None
        app.state.evaluation_limiter = anyio.CapacityLimiter(max(1, s.evaluation_concurrency, s.scoring_workers))
        try:
            yield
        finally:
            app.state.jobs.close()
            if app.state.scoring_pool is not None:
                app.state.scoring_pool.close()
            engine.dispose()

    # Swagger UI from the assets fastapi-offline ships, served by this app: /docs works with no internet and
    # sends no request to another host (ReDoc is left out: its page loads its logo from redoc.ly)
    app = FastAPIOffline(
        redoc_url=None,
        static_url="/static/api-docs",
        favicon_url="/favicon.svg",
        swagger_ui_parameters={"validatorUrl": None},
        title="fitref",
        version=__version__,
        summary="Certified reference fits, test datasets and scoring for geometric fitting software.",
        description=(
            "Download certified test datasets, submit your software's fitted parameters and get them scored "
            "against extended-precision reference fits, with uncertainty bounds and ISO 14253-1 verdicts. "
            "Every error answers `{\"error\": <type>, \"detail\": <sentence>}`. Numbers may be JSON numbers or "
            "decimal strings; the service always writes decimal strings.\n\n"
            "Canonical parameters, the accepted alternative forms (diameter, a cone's apex or NIST distance, the "
            "TraCIM cone convention), the definition of every measure, what a submitted number's quantization is, "
            "the verdict rule and the relative objective excess (E_T − E_R)/E_R are in the conventions: "
            "[/conventions](/conventions) (docs/conventions.md in the repository)."
        ),
        lifespan=lifespan,
        openapi_tags=[
            {"name": "meta", "description": "Health and the features the service knows."},
            {"name": "datasets", "description": "The catalogue of certified datasets and their downloads."},
            {"name": "evaluations", "description": "Scoring of submitted fits against the reference."},
            {"name": "participants", "description": "Participants identified by API key, and their history."},
            {"name": "test-runs", "description": "Blind test runs in the TraCIM manner, with certificates."},
            {"name": "fits", "description": "Certified reference fits of your own points."},
            {"name": "keys", "description": "The public keys that verify the service's signed certificates."},
        ],
    )
    app.state.settings = settings or get_settings()
    app.add_middleware(BodyLimitMiddleware, limits_getter=lambda: (app.state.settings.body_limits(),
                                                                  app.state.settings.max_body_bytes))
    app.add_middleware(SecurityMiddleware)  # outermost: its headers go on every answer, the 413 included

    @app.exception_handler(ServiceError)
    async def _service_error(request: Request, exc: ServiceError):
        retry = getattr(exc, "retry_after", None)
        return _error(exc.status_code, exc.kind, exc.message, request=request,
                      headers={"Retry-After": str(retry)} if retry else None)

    @app.exception_handler(FitrefError)
    async def _reference_error(request: Request, exc: FitrefError):
        if isinstance(exc, NotFoundError):
            return _error(404, type(exc).__name__, str(exc), request=request)
        if isinstance(exc, InputError):
            return _error(422, getattr(exc, "kind", type(exc).__name__), str(exc), request=request)
        log.exception("unexpected reference error")
        return _error(500, "InternalError", "the service failed to handle this request")

    @app.exception_handler(RequestValidationError)
    async def _validation_error(request: Request, exc: RequestValidationError):
        status, kind, detail = validation_sentence(exc.errors())
        return _error(status, kind, detail)

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException):
        kind = _HTTP_KINDS.get(exc.status_code, "HTTPError")
        detail = exc.detail if isinstance(exc.detail, str) else json.dumps(exc.detail)
        if exc.status_code == 404 and detail == "Not Found":
            detail = f"there is nothing at {request.url.path}"
        elif exc.status_code == 405:
            detail = f"{request.method} is not allowed on {request.url.path}"
        return _error(exc.status_code, kind, detail, headers=getattr(exc, "headers", None), request=request)

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception):
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return _error(500, "InternalError", "the service failed to handle this request")

    from .api.main import api_router
    from .web.pages import router as web_router
    from .web.runs import router as runs_router

    app.include_router(api_router)
    app.include_router(web_router)
    app.include_router(runs_router)
    return app


app = create_app()

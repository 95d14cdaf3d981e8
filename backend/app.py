"""The clinic backend's FastAPI application: ``uvicorn --factory backend.app:create_app``.

Start-up and shutdown work goes in *lifespan hooks*: async context managers taking the app, entered in order
at start-up and exited in reverse at shutdown. ``default_lifespan_hooks()`` lists the standard ones; pass
``create_app(settings, lifespan_hooks=[...])`` for another list, or append to ``app.state.lifespan_hooks``
before the app starts.
"""

from __future__ import annotations

import asyncio
import logging
import sys
from collections.abc import AsyncIterator, Callable, Sequence
from contextlib import AbstractAsyncContextManager, AsyncExitStack, asynccontextmanager
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from fastapi import APIRouter, FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from sqlalchemy import text
from sqlalchemy.exc import IntegrityError, OperationalError, SQLAlchemyError

from backend.api import api_router, root_router
from backend.audit.client import ClientAddressMiddleware
from backend.auth.throttle import LoginThrottle
from backend.bus.lifespan import bus_lifespan
from backend.db import create_db_engine, create_session_factory
from backend.db.migrate import upgrade_head
from backend.deps import DbSession
from backend.frontend import frontend_router
from backend.seed import demo_banner, ensure_demo_password, seed_demo
from backend.settings import Settings, get_settings

log = logging.getLogger("backend")

LifespanHook = Callable[[FastAPI], AbstractAsyncContextManager[Any]]

try:
    VERSION = version("rehab-platform")
except PackageNotFoundError:  # running from a source tree that was never installed
    VERSION = "0.0.0"


# --- lifespan hooks -------------------------------------------------------------------------------------


def _prepare_database(app: FastAPI) -> None:
    settings: Settings = app.state.settings
    if settings.auto_migrate:
        upgrade_head(settings.sqlalchemy_url)
    if settings.demo_clinic:
        password, _generated = ensure_demo_password(settings)
        with app.state.sessionmaker() as db:
            seeded = seed_demo(db, password)
        if seeded:
            log.warning("seeded the demo clinic (users admin, clinician, therapist; patients P-0001, P-0002)")
        if not settings.demo_password:  # a generated password: show it, it is in no configuration
            print(demo_banner(settings, password), file=sys.stderr, flush=True)


@asynccontextmanager
async def database_lifespan(app: FastAPI) -> AsyncIterator[None]:
    """Migrate to head (``REHAB_AUTO_MIGRATE``), seed the demo clinic (``REHAB_DEMO_CLINIC``); dispose at exit."""
    await asyncio.to_thread(_prepare_database, app)
    try:
        yield
    finally:
        app.state.engine.dispose()


def default_lifespan_hooks() -> list[LifespanHook]:
    """The hooks every backend runs, in start-up order. Add the bus bridge (and the like) here, after the database."""
    return [database_lifespan, bus_lifespan]


# --- errors ---------------------------------------------------------------------------------------------

_LOCATIONS = {"body", "query", "path", "header", "cookie"}


class FieldError(BaseModel):
    field: str = Field(description='The field, dotted (e.g. "params.R_a"); empty for the request as a whole')
    message: str
    type: str = Field(description="The kind of error, e.g. missing, string_too_long, int_parsing")


class ValidationErrorBody(BaseModel):
    """What every 422 answers: one readable line, and the problems field by field."""

    detail: str = Field(description='Every problem in one line ("mass_kg: Input should be …")')
    errors: list[FieldError] = Field(default_factory=list, description="Per field; absent when a service refused "
                                                                       "the values together")


def _document_validation_errors(app: FastAPI) -> None:
    """The OpenAPI document's 422 is FastAPI's default shape (``detail`` a list); answer it with ours instead."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schemas = generate().setdefault("components", {}).setdefault("schemas", {})
            if "HTTPValidationError" in schemas:
                body = ValidationErrorBody.model_json_schema(ref_template="#/components/schemas/{model}")
                schemas.update(body.pop("$defs"))
                schemas["HTTPValidationError"] = body
                schemas.pop("ValidationError", None)  # FastAPI's item of ``detail``, referenced by nothing else now
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


def _field(loc: Sequence[Any]) -> str:
    parts = [str(p) for p in loc]
    if parts and parts[0] in _LOCATIONS:
        parts = parts[1:]
    return ".".join(parts)


async def _validation_error(_request: Request, exc: Exception) -> JSONResponse:
    """422 with a readable ``detail`` naming each field ("mass_kg: Input should be …") and ``errors`` per field."""
    assert isinstance(exc, RequestValidationError)
    errors = []
    for err in exc.errors():
        message = str(err.get("msg", "Invalid value")).removeprefix("Value error, ")
        errors.append({"field": _field(err.get("loc", ())), "message": message, "type": err.get("type", "")})
    detail = "; ".join(f"{e['field']}: {e['message']}" if e["field"] else e["message"] for e in errors)
    return JSONResponse(
        {"detail": detail or "Invalid request", "errors": errors}, status_code=status.HTTP_422_UNPROCESSABLE_CONTENT
    )


async def _database_unavailable(request: Request, exc: Exception) -> JSONResponse:
    log.error("database error on %s %s: %s", request.method, request.url.path, exc)
    return JSONResponse(
        {"detail": "The database is unavailable; try again shortly"}, status_code=status.HTTP_503_SERVICE_UNAVAILABLE
    )


async def _integrity_error(request: Request, exc: Exception) -> JSONResponse:
    """A constraint the route did not check first (a race, usually): 409, not a 500."""
    log.warning("integrity error on %s %s: %s", request.method, request.url.path, exc)
    return JSONResponse(
        {"detail": "The change conflicts with existing records; reload and try again"},
        status_code=status.HTTP_409_CONFLICT,
    )


async def _internal_error(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return JSONResponse(
        {"detail": "Internal server error; it has been logged"}, status_code=status.HTTP_500_INTERNAL_SERVER_ERROR
    )


# --- system routes --------------------------------------------------------------------------------------

system_router = APIRouter(prefix="/api/v1", tags=["system"])


@system_router.get("/health")
def health(db: DbSession) -> JSONResponse:
    """Liveness and database reachability; no token needed."""
    try:
        db.execute(text("SELECT 1"))
    except SQLAlchemyError:
        return JSONResponse(
            {"status": "degraded", "database": "unavailable", "detail": "The database does not answer"},
            status_code=status.HTTP_503_SERVICE_UNAVAILABLE,
        )
    return JSONResponse({"status": "ok", "database": "ok"})


# --- the app --------------------------------------------------------------------------------------------


def create_app(settings: Settings | None = None, *, lifespan_hooks: Sequence[LifespanHook] | None = None) -> FastAPI:
    """The backend app for ``settings`` (default: the environment's). No I/O happens until it starts."""
    settings = settings or get_settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async with AsyncExitStack() as stack:
            for hook in list(app.state.lifespan_hooks):
                await stack.enter_async_context(hook(app))
            yield

    app = FastAPI(
        title="Rehab Platform clinic API",
        version=VERSION,
        description="Patients, therapy sessions, live telemetry and audit for sEMG-driven rehabilitation robots.",
        openapi_url="/api/v1/openapi.json",
        docs_url="/api/v1/docs",
        redoc_url=None,
        lifespan=lifespan,
    )
    engine = create_db_engine(settings.sqlalchemy_url)
    app.state.settings = settings
    app.state.engine = engine
    app.state.sessionmaker = create_session_factory(engine, settings=settings)
    app.state.lifespan_hooks = list(default_lifespan_hooks() if lifespan_hooks is None else lifespan_hooks)
    app.state.login_throttle = LoginThrottle(settings.login_address_limit)

    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_credentials=True,
            allow_methods=["*"],
            allow_headers=["*"],
        )

    app.add_middleware(ClientAddressMiddleware)  # the audit log's "from where"

    app.add_exception_handler(RequestValidationError, _validation_error)
    _document_validation_errors(app)
    app.add_exception_handler(OperationalError, _database_unavailable)
    app.add_exception_handler(IntegrityError, _integrity_error)
    app.add_exception_handler(Exception, _internal_error)

    app.include_router(system_router)
    app.include_router(api_router)
    app.include_router(root_router)
    app.include_router(frontend_router(settings.frontend_dist))  # last: its catch-all must shadow nothing
    return app

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy.exc import OperationalError

from backend.app import create_app, database_lifespan, default_lifespan_hooks
from backend.frontend import NOT_BUILT
from tests.backend.conftest import test_settings
from tests.backend.helpers import DEMO_PASSWORD, login

UNREACHABLE = "postgresql://postgres@127.0.0.1:1/nothing"  # nothing listens on port 1


def _client(tmp_path: Path, db_url: str = "sqlite://", **overrides) -> TestClient:
    return TestClient(create_app(test_settings(db_url, tmp_path, **overrides), lifespan_hooks=[]))


def test_health(app_client: TestClient) -> None:
    r = app_client.get("/api/v1/health")
    assert (r.status_code, r.json()) == (200, {"status": "ok", "database": "ok"})


def test_health_reports_an_unreachable_database(tmp_path: Path) -> None:
    with _client(tmp_path, UNREACHABLE) as client:
        r = client.get("/api/v1/health")
    assert r.status_code == 503
    assert r.json() == {"status": "degraded", "database": "unavailable", "detail": "The database does not answer"}


def test_database_errors_in_routes_are_503_json(tmp_path: Path) -> None:
    with _client(tmp_path, UNREACHABLE) as client:
        r = client.post("/api/v1/auth/login", data={"username": "a", "password": "b"})
    assert r.status_code == 503
    assert r.json() == {"detail": "The database is unavailable; try again shortly"}


def test_unexpected_errors_are_json_500(tmp_path: Path) -> None:
    app = create_app(test_settings("sqlite://", tmp_path), lifespan_hooks=[])

    @app.get("/api/v1/boom")
    def boom() -> None:
        raise RuntimeError("kaboom")

    app.router.routes.insert(0, app.router.routes.pop())  # before the frontend's catch-all
    with TestClient(app, raise_server_exceptions=False) as client:
        r = client.get("/api/v1/boom")
    assert r.status_code == 500
    assert r.json() == {"detail": "Internal server error; it has been logged"}


def test_unchecked_constraint_violations_are_409(app_client: TestClient) -> None:
    app = app_client.app

    @app.post("/api/v1/dup")  # type: ignore[attr-defined]
    def dup() -> None:
        from backend.db import Patient

        with app.state.sessionmaker() as db:  # type: ignore[attr-defined]
            db.add(Patient(code="P-0001", full_name="x", height_m=1.7, mass_kg=70, forearm_length_m=0.4,
                           affected_side="left"))  # fmt: skip
            db.commit()

    app.router.routes.insert(0, app.router.routes.pop())  # type: ignore[attr-defined]
    r = app_client.post("/api/v1/dup")
    assert r.status_code == 409
    assert r.json() == {"detail": "The change conflicts with existing records; reload and try again"}


def test_openapi_and_docs_live_under_api_v1(tmp_path: Path) -> None:
    with _client(tmp_path) as client:
        spec = client.get("/api/v1/openapi.json")
        assert spec.status_code == 200
        paths = spec.json()["paths"]
        assert {"/api/v1/auth/login", "/api/v1/auth/me", "/api/v1/patients", "/api/v1/patients/{patient_id}",
                "/api/v1/health", "/api/v1/users", "/api/v1/audit"} <= set(paths)  # fmt: skip
        assert client.get("/api/v1/docs").status_code == 200
        assert client.get("/api/v1/nope").json() == {"detail": "Not Found"}
        assert client.get("/api/v1/nope").status_code == 404


def test_openapi_documents_the_422_that_validation_errors_answer(tmp_path: Path) -> None:
    """The document's 422 is this app's shape (``detail`` a string, ``errors`` per field), not FastAPI's default."""
    with _client(tmp_path) as client:
        spec = client.get("/api/v1/openapi.json").json()
        answered = client.post("/api/v1/auth/login", data={"username": "admin"})
    schemas = spec["components"]["schemas"]
    assert "ValidationError" not in schemas
    body = schemas["HTTPValidationError"]
    assert (body["required"], body["properties"]["detail"]["type"]) == (["detail"], "string")
    assert body["properties"]["errors"]["items"] == {"$ref": "#/components/schemas/FieldError"}
    assert schemas["FieldError"]["required"] == ["field", "message", "type"]
    login = spec["paths"]["/api/v1/auth/login"]["post"]["responses"]["422"]
    assert login["content"]["application/json"]["schema"] == {"$ref": "#/components/schemas/HTTPValidationError"}
    assert answered.status_code == 422
    assert answered.json() == {"detail": "password: Field required",
                               "errors": [{"field": "password", "message": "Field required", "type": "missing"}]}


def test_cors_only_for_configured_origins(tmp_path: Path) -> None:
    with _client(tmp_path, cors_origins=["http://localhost:5173"]) as client:
        ok = client.get("/api/v1/health", headers={"Origin": "http://localhost:5173"})
        assert ok.headers["access-control-allow-origin"] == "http://localhost:5173"
        other = client.get("/api/v1/health", headers={"Origin": "http://evil.example"})
        assert "access-control-allow-origin" not in other.headers
    with _client(tmp_path) as client:
        r = client.get("/api/v1/health", headers={"Origin": "http://localhost:5173"})
        assert "access-control-allow-origin" not in r.headers


def test_dashboard_not_built_is_503(tmp_path: Path) -> None:
    with _client(tmp_path, frontend_dist=tmp_path / "missing") as client:
        for path in ("/", "/patients/3"):
            r = client.get(path)
            assert r.status_code == 503
            assert r.json() == {"detail": NOT_BUILT}
    assert NOT_BUILT == "The dashboard is not built: run `make run` (or `npm --prefix frontend run build`)"


def test_dashboard_files_and_spa_fallback(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    (dist / "assets").mkdir(parents=True)
    (dist / "index.html").write_text("<!doctype html><title>rehab</title>")
    (dist / "assets" / "app-123.js").write_text("console.log(1)")
    (dist / "favicon.svg").write_text("<svg/>")
    (tmp_path / "secret.txt").write_text("no")
    with _client(tmp_path, frontend_dist=dist) as client:
        for path in ("/", "/patients/3", "/sessions/7/live"):
            r = client.get(path)
            assert r.status_code == 200 and "<title>rehab</title>" in r.text, path
            assert r.headers["cache-control"] == "no-cache"
        r = client.get("/assets/app-123.js")
        assert r.status_code == 200 and r.text == "console.log(1)"
        assert "immutable" in r.headers["cache-control"]
        assert client.get("/favicon.svg").text == "<svg/>"
        assert client.get("/assets/missing-456.js").status_code == 404
        for path in ("/api/v1/unknown", "/api", "/viewer", "/viewer/scene"):
            r = client.get(path)
            assert (r.status_code, r.json()) == (404, {"detail": "Not Found"}), path
        assert client.get("/%2e%2e/secret.txt").status_code == 404
        assert client.head("/").status_code == 200


def test_start_up_migrates_and_seeds_an_empty_database(
    new_database, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = new_database("sqlite")
    settings = test_settings(url, tmp_path / "data", auto_migrate=True, demo_clinic=True, demo_password="")
    with TestClient(create_app(settings)) as client:
        password = (tmp_path / "data" / "demo-password.txt").read_text().strip()
        assert client.get("/api/v1/health").json()["database"] == "ok"
        token = login(client, "admin", password)
        assert token
    err = capsys.readouterr().err
    assert f"with password {password}" in err
    # a second start neither re-seeds nor changes the password
    with TestClient(create_app(settings)) as client:
        login(client, "clinician", password)
        r = client.get("/api/v1/patients", headers={"Authorization": f"Bearer {login(client, 'admin', password)}"})
        assert r.json()["total"] == 2


def test_start_up_with_a_configured_demo_password_prints_nothing(
    new_database, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    settings = test_settings(new_database("sqlite"), tmp_path, auto_migrate=True, demo_clinic=True)
    with TestClient(create_app(settings)) as client:
        login(client, "therapist", DEMO_PASSWORD)
    assert DEMO_PASSWORD not in capsys.readouterr().err


def test_lifespan_hooks_run_in_order_and_unwind_in_reverse(db_url: str, tmp_path: Path) -> None:
    calls: list[str] = []

    def hook(name: str):
        @asynccontextmanager
        async def _hook(app: FastAPI) -> AsyncIterator[None]:
            assert app.state.sessionmaker is not None and app.state.settings.environment == "test"
            calls.append(f"start {name}")
            yield
            calls.append(f"stop {name}")

        return _hook

    assert default_lifespan_hooks()[0] is database_lifespan
    app = create_app(test_settings(db_url, tmp_path), lifespan_hooks=[database_lifespan, hook("a")])
    app.state.lifespan_hooks.append(hook("b"))
    with TestClient(app) as client:
        assert client.get("/api/v1/health").status_code == 200
        assert calls == ["start a", "start b"]
    assert calls == ["start a", "start b", "stop b", "stop a"]


def test_engine_is_shared_through_app_state(app_client: TestClient) -> None:
    app = app_client.app
    assert app.state.sessionmaker.kw["bind"] is app.state.engine  # type: ignore[attr-defined]
    with pytest.raises(OperationalError):
        create_app(test_settings(UNREACHABLE, Path("/tmp")), lifespan_hooks=[]).state.engine.connect()

"""The session list under load: ``GET /api/v1/sessions`` with 50 concurrent clients on a real uvicorn.

The backend runs as the launcher starts it (``uvicorn --factory backend.app:create_app``, one process; bus
and viewer off) on a database holding a clinic's worth of history: ``SESSIONS`` sessions of the three
controllers over ``PATIENTS`` patients, ended (stopped, a few faulted) with their summaries, as the
recorder leaves them. The clients sign in once through ``/api/v1/auth/login`` (one clinician's token) and
each keeps one connection, asking for one page of 50 after the other (a random page of the list, as
people page through it) for ``seconds`` after a short warm-up.

Figures: latency p50 / p99 / max, requests per second, errors, the CPU of the server process and of the
clients (this process: both share the machine's cores), and the connections PostgreSQL accepted meanwhile
(the app's pool keeps 5 and opens up to 10 more, each closed when it is returned to a full pool). Baseline in the same run: ``GET
/api/v1/health`` (no token; one ``SELECT 1``) under the same load, and each endpoint asked by one client
alone; ``vs_health`` is list / health at p50 and p99.

``python -m benchmarks --only session_list [--quick]``.
"""

from __future__ import annotations

import asyncio
import random
import ssl
import time

import numpy as np

from benchmarks import clinic

SESSIONS = 2000
PATIENTS = 100
PAGE = 50
CLIENTS = 50
WARMUP_S = 2.0
KINDS = (("pvsed-1", "tpi"), ("end-effector-1", "stiffness_mapping"), ("cable-arm-1", "prescribed_performance"))


def _section(message: str) -> None:
    clinic.progress("session_list", message)


def _summary(controller: str) -> dict:
    """A summary as the recorder computes it when a session ends (``controllers.simulate.summary``)."""
    from backend.recorder.recorder import _jsonable
    from controllers.simulate.summary import summarise
    from devices.protocol.columns import column_names, mode_name

    t = np.arange(2000) / 500.0
    series = {k: v.astype(np.float32) for k, v in clinic.signals(column_names(controller), t).items()}
    return _jsonable(summarise(series, [mode_name(c) for c in series["mode"]], t.size / 500.0))


def _seed(sessionmaker, sessions: int, patients: int) -> None:
    from backend.db.base import utcnow
    from backend.db.models import TherapySession

    user_id, patient_ids = clinic.seed_clinic(sessionmaker, patients)
    summaries = {controller: _summary(controller) for _, controller in KINDS}
    rng = random.Random(0)
    with sessionmaker() as db:
        for k in range(sessions):
            device_id, controller = KINDS[k % len(KINDS)]
            faulted = rng.random() < 0.05
            db.add(TherapySession(
                patient_id=rng.choice(patient_ids), device_id=device_id, controller=controller,
                params={"duration_s": 1800.0} if k % 4 else {}, status="faulted" if faulted else "stopped",
                supervision=("remote", "local")[k % 2], created_by_id=user_id, started_at=utcnow(),
                stopped_at=utcnow(), sample_count=900_000, last_seq=44_999, summary=summaries[controller],
                fault_reason=("the device's watchdog tripped: commands missing for 20 periods" if faulted else "")))
        db.commit()


async def _load(url: str, headers: dict, path_of, clients: int, warmup_s: float, seconds: float,
                at_start) -> dict:
    """``clients`` clients, one keep-alive connection each, asking one request after the other: for
    ``warmup_s`` (not counted: connections, caches, the server's pool), then ``at_start()`` and ``seconds``
    measured."""
    import httpx

    latencies: list[float] = []
    errors = 0

    async def client_loop(client: httpx.AsyncClient, stop_at: float, record: bool) -> None:
        nonlocal errors
        rng = random.Random()
        while time.monotonic() < stop_at:
            t0 = time.perf_counter()
            try:
                response = await client.get(path_of(rng))
                ok = response.status_code == 200
            except httpx.HTTPError:
                ok = False
            if record:
                latencies.append(time.perf_counter() - t0)
                errors += 0 if ok else 1

    limits = httpx.Limits(max_connections=1, max_keepalive_connections=1)
    tls = ssl.create_default_context()  # unused (plain HTTP), but each client would build its own: ~20 ms
    pool = [httpx.AsyncClient(base_url=url, headers=headers, timeout=60.0, limits=limits, verify=tls)
            for _ in range(clients)]
    try:
        stop = time.monotonic() + warmup_s
        await asyncio.gather(*(client_loop(c, stop, False) for c in pool))
        started = at_start()
        t0 = time.monotonic()
        await asyncio.gather(*(client_loop(c, t0 + seconds, True) for c in pool))
        wall = time.monotonic() - t0
    finally:
        await asyncio.gather(*(c.aclose() for c in pool))
    return {"latencies": latencies, "errors": errors, "wall_s": wall, "started": started}


def _connections_opened(url: str) -> int | None:
    """How many connections PostgreSQL has accepted for the database (``pg_stat_database.sessions``; a
    connection that ends reports at once); None for SQLite (it runs inside the server process)."""
    if not url.startswith("postgresql"):
        return None
    import psycopg

    with psycopg.connect(url, autocommit=True) as conn:
        return int(conn.execute("SELECT sessions FROM pg_stat_database WHERE datname = current_database()")
                   .fetchone()[0])


def _measure(server: clinic.Server, name: str, path_of, clients: int, seconds: float, warmup_s: float) -> dict:
    import os

    def at_start() -> tuple:
        return (_connections_opened(server.database_url), clinic.cpu_seconds(server.process.pid),
                clinic.cpu_seconds(os.getpid()))

    out = asyncio.run(_load(server.url, server.headers, path_of, clients, warmup_s, seconds, at_start))
    cpu_after = clinic.cpu_seconds(server.process.pid), clinic.cpu_seconds(os.getpid())
    opened, cpu_server, cpu_me = out["started"]
    wall = out["wall_s"]
    cpu = {"server": clinic.cores(cpu_server, cpu_after[0], wall), "clients": clinic.cores(cpu_me, cpu_after[1], wall)}
    result = {"clients": clients, "requests": len(out["latencies"]), "errors": out["errors"],
              "requests_per_s": round(len(out["latencies"]) / wall, 1),
              **clinic.percentiles_ms(out["latencies"]), "cpu_cores": cpu}
    if opened is not None:
        time.sleep(0.5)  # the pool's closed connections report as their backends exit
        # minus this count's own connection
        result["postgres_connections_opened"] = max(0, _connections_opened(server.database_url) - opened - 1)
    result.pop("count", None)
    _section(f"  {name}, {clients} client(s): p50 {result.get('p50_ms')} ms, p99 {result.get('p99_ms')} ms, "
             f"{result['requests_per_s']} req/s, {result['errors']} errors, cpu {result['cpu_cores']}")
    return result


def _one(kind: str, sessions: int, seconds: float, clients: int, warmup_s: float, one_client_s: float) -> dict:
    import httpx

    from backend.db import create_db_engine, create_session_factory

    with clinic.database(kind) as url:
        if url is None:
            return {"skipped": "PostgreSQL did not answer"}
        with clinic.clinic_server(url) as server:
            engine = create_db_engine(url)
            try:
                _section(f"{kind}: seeding {sessions} sessions of {PATIENTS} patients…")
                _seed(create_session_factory(engine), sessions, PATIENTS)
            finally:
                engine.dispose()
            pages = max(1, -(-sessions // PAGE))
            check = httpx.get(f"{server.url}/api/v1/sessions", params={"limit": PAGE}, headers=server.headers,
                              timeout=30.0)
            check.raise_for_status()
            body = check.json()

            def list_path(rng: random.Random) -> str:
                return f"/api/v1/sessions?offset={PAGE * rng.randrange(pages)}&limit={PAGE}"

            def health_path(_rng: random.Random) -> str:
                return "/api/v1/health"

            result: dict = {"database": kind, "sessions": sessions, "patients": PATIENTS, "page": PAGE,
                            "total_reported": body["total"], "items_per_page": len(body["items"]),
                            "page_bytes": len(check.content), "seconds": seconds}
            for name, path_of in (("list", list_path), ("health", health_path)):
                _section(f"{kind}: GET {path_of(random.Random(0))} — one client, then {clients} for {seconds:g} s…")
                result[f"{name}_one_client"] = _measure(server, name, path_of, 1, one_client_s, warmup_s)
                result[name] = _measure(server, name, path_of, clients, seconds, warmup_s)
            result["machine_load"] = clinic.machine_load()
            lst, health = result["list"], result["health"]
            result["list_vs_health"] = {q: round(lst[f"{q}_ms"] / max(health[f"{q}_ms"], 1e-6), 2)
                                        for q in ("p50", "p99")}
    return result


def run(sessions: int = SESSIONS, seconds: float = 15.0, clients: int = CLIENTS,
        databases: tuple[str, ...] = ("postgres",), warmup_s: float = WARMUP_S, one_client_s: float = 3.0) -> dict:
    """Each of ``databases`` with ``sessions`` sessions: the list, then health, by one client alone for
    ``one_client_s`` and by ``clients`` at once for ``seconds`` (each after ``warmup_s`` of the same load)."""
    results = {}
    for kind in databases:
        began = time.monotonic()
        results[kind] = _one(kind, sessions, seconds, clients, warmup_s, one_client_s)
        results[kind]["duration_s"] = round(time.monotonic() - began, 1)
    return results

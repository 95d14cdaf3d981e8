"""The permission matrix, read off the routes themselves: who may call each endpoint of the API.

``python -m backend.permissions > docs/permissions.md`` writes it (a test keeps the page equal to the code,
and another calls every route as every role). A route's access is the roles of its ``require_roles``
dependency, else "signed in" when it needs the current user, else "anyone"; the live WebSockets check the
access token they are given in the query.
"""

from __future__ import annotations

from collections.abc import Iterator

from fastapi import FastAPI
from fastapi.routing import APIRoute, APIWebSocketRoute, iter_route_contexts

from backend.db import ROLES
from backend.deps import get_current_user

ANYONE = "anyone"
SIGNED_IN = "signed in"


def _calls(dependant) -> Iterator:
    for dependency in dependant.dependencies:
        yield dependency.call
        yield from _calls(dependency)


def access(route: APIRoute) -> tuple[str, ...] | str:
    """The roles allowed (a tuple), or ``SIGNED_IN`` / ``ANYONE``."""
    calls = list(_calls(route.dependant))
    roles = [getattr(call, "roles", None) for call in calls if getattr(call, "roles", None)]
    if roles:
        return tuple(role for role in ROLES if all(role in allowed for allowed in roles))
    return SIGNED_IN if get_current_user in calls else ANYONE


def matrix(app: FastAPI) -> list[tuple[str, str, tuple[str, ...] | str]]:
    """(method, path, access) of every API route, in path order."""
    rows = []
    for context in iter_route_contexts(app.routes):  # through the included routers, with their prefixes
        route, path = context.route, context.path
        if not path.startswith("/api/"):
            continue
        if isinstance(route, APIRoute):
            for method in sorted((context.methods or set()) - {"HEAD", "OPTIONS"}):
                rows.append((method, path, access(route)))
        elif isinstance(route, APIWebSocketRoute):
            rows.append(("WS", path, f"{SIGNED_IN} (token)"))
    return sorted(rows, key=lambda row: (row[1], row[0]))


def format_markdown(app: FastAPI) -> str:
    lines = [
        "# Permissions",
        "",
        "Who may call each endpoint. Generated from the routes' own dependencies (`python -m backend.permissions >",
        "docs/permissions.md`); `tests/backend/test_permissions.py` keeps this page equal to the code and calls",
        "every route as every role. Roles: **admin** manages users and devices and reads the audit log;",
        "**clinician** manages patients, their presets and sessions; **therapist** runs sessions and changes modes and",
        "parameters. Without a token only the routes marked *anyone* answer (401 otherwise); a role marked — gets",
        "403 \"Your role (…) may not do this\". The E-stop is open to every signed-in user on purpose: whoever",
        "sees a danger may stop the device. *(token)*: a WebSocket checks the access token given in its `token`",
        "query.",
        "",
        "| method | path | " + " | ".join(ROLES) + " |",
        "|---|---|" + "---|" * len(ROLES),
    ]
    for method, path, allowed in matrix(app):
        if isinstance(allowed, tuple):
            cells = ["yes" if role in allowed else "—" for role in ROLES]
        else:
            cells = [allowed] * len(ROLES)
        lines.append(f"| {method} | `{path}` | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    from backend.app import create_app
    from backend.settings import Settings

    print(format_markdown(create_app(Settings(bus_enabled=False))), end="")

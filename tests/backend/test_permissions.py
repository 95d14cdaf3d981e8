"""The permission matrix: the documented page is the code's, and every route answers every role by it."""

from __future__ import annotations

import re
from pathlib import Path

from backend.permissions import ANYONE, format_markdown, matrix
from tests.backend.helpers import auth_headers

DOC = Path(__file__).resolve().parents[2] / "docs" / "permissions.md"
ROLES_OF_DEMO = {"admin": "admin", "clinician": "clinician", "therapist": "therapist"}


def test_the_documented_matrix_is_the_codes(app_client):
    assert DOC.read_text() == format_markdown(app_client.app), \
        "docs/permissions.md is stale: python -m backend.permissions > docs/permissions.md"


def test_every_route_answers_every_role_as_the_matrix_says(app_client):
    headers = {user: auth_headers(app_client, user) for user in ROLES_OF_DEMO}
    checked = 0
    for method, path, allowed in matrix(app_client.app):
        if method == "WS":
            continue
        url = re.sub(r"\{[^}]+\}", "1", path)
        body = {"json": {}} if method in ("POST", "PUT", "PATCH") else {}
        anonymous = app_client.request(method, url, **body)
        if allowed == ANYONE:
            assert anonymous.status_code != 401, (method, path)
            continue
        assert anonymous.status_code == 401, (method, path, anonymous.status_code)
        for user, role in ROLES_OF_DEMO.items():
            if path == "/api/v1/auth/logout":  # it signs the token out: use one of its own
                headers[user], signed_out = auth_headers(app_client, user), headers[user]
                response = app_client.request(method, url, headers=signed_out, **body)
            else:
                response = app_client.request(method, url, headers=headers[user], **body)
            if isinstance(allowed, tuple) and role not in allowed:
                assert response.status_code == 403, (method, path, role, response.status_code)
                assert response.json()["detail"] == f"Your role ({role}) may not do this"
            else:
                assert response.status_code not in (401, 403), (method, path, role, response.status_code,
                                                                response.text[:200])
            checked += 1
    assert checked > 80  # every signed-in route × three roles

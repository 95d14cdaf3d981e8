"""Serve the built dashboard (``frontend/dist``): its files, and ``index.html`` for any other page path.

Paths under ``/api`` and ``/viewer`` are never answered with the dashboard (an unknown API path is a JSON 404).
The folder is looked at on every request, so building the frontend while the backend runs just works.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, HTTPException, status
from fastapi.responses import FileResponse, JSONResponse, Response

NOT_BUILT = "The dashboard is not built: run `make run` (or `npm --prefix frontend run build`)"
RESERVED_PREFIXES = ("api", "viewer")
_IMMUTABLE = "public, max-age=31536000, immutable"  # Vite puts content-hashed files under assets/


def frontend_router(dist: Path) -> APIRouter:
    """A catch-all router; include it after every other router."""
    router = APIRouter(include_in_schema=False)

    @router.api_route("/{path:path}", methods=["GET", "HEAD"])
    def serve(path: str) -> Response:
        first = path.split("/", 1)[0]
        if first in RESERVED_PREFIXES:
            raise HTTPException(status.HTTP_404_NOT_FOUND, "Not Found")
        root = dist.resolve()
        index = root / "index.html"
        if not index.is_file():
            return JSONResponse({"detail": NOT_BUILT}, status_code=status.HTTP_503_SERVICE_UNAVAILABLE)
        if path:
            candidate = (root / path).resolve()
            if not candidate.is_relative_to(root):
                raise HTTPException(status.HTTP_404_NOT_FOUND, "Not Found")
            if candidate.is_file():
                cache = _IMMUTABLE if first == "assets" else "no-cache"
                return FileResponse(candidate, headers={"Cache-Control": cache})
            if "." in path.rsplit("/", 1)[-1]:  # a missing file (script, image …), not a page
                raise HTTPException(status.HTTP_404_NOT_FOUND, "Not Found")
        return FileResponse(index, headers={"Cache-Control": "no-cache"})

    return router

"""Every router of the backend, in one list. To add one: import it and add an ``include_router`` line.

``api_router`` is mounted at ``/api/v1`` (so a router declares only its own prefix, e.g. ``/sessions``).
``root_router`` is for the few routes outside ``/api/v1`` (e.g. the 3D viewer under ``/viewer``); the
frontend's catch-all is added after both, so nothing here is shadowed by it.
"""

from __future__ import annotations

from fastapi import APIRouter

from backend.audit.routes import router as audit_router
from backend.auth.routes import router as auth_router
from backend.calibrations.routes import router as calibrations_router
from backend.patients.routes import router as patients_router
from backend.presets.routes import router as presets_router
from backend.users.routes import router as users_router
from backend.catalog.routes import router as controllers_router
from backend.devices.routes import router as devices_router
from backend.sessions.routes import router as sessions_router
from backend.viewer.routes import router as viewer_router

api_router = APIRouter(prefix="/api/v1")
api_router.include_router(auth_router)
api_router.include_router(users_router)
api_router.include_router(patients_router)
api_router.include_router(calibrations_router)
api_router.include_router(presets_router)
api_router.include_router(audit_router)
api_router.include_router(devices_router)
api_router.include_router(controllers_router)
api_router.include_router(sessions_router)

root_router = APIRouter()
root_router.include_router(viewer_router)

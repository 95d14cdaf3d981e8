"""The 3D viewer service: a viser server on 127.0.0.1 that the backend serves and proxies.

Each browser viewer connects through the backend's authenticated proxy (``backend.viewer.routes``), which
puts the ticket's ``session``, ``viewer`` (a key handed to that page only) and ``user`` into the upstream
WebSocket's query. On connect the service reads the session from the database and gives that client its
own scene (``client.scene``) for the session's device: the elbow for ``tpi``, the planar arm for the two
2-DOF laws, with the law's link lengths and stiffness range (``geometry.planar_setup``).

- A live session's viewers follow its telemetry (every viewer only its own session's): the bus thread's
  ``on_batch`` keeps each session's ``LiveTrack`` and redraws its viewers at ``UPDATE_HZ``, trails at
  ``TRAIL_HZ``.
- An ended session's viewer replays its recording: the service reads it once (``tracks.load_recording``,
  cached for a few sessions), shows its first sample, and ``seek`` (the dashboard's time slider, through
  ``PUT /api/v1/sessions/{id}/viewer/replay``) shows the sample at any time with the trail up to it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser
from sqlalchemy.orm import Session, sessionmaker

from backend.db.models import TherapySession
from backend.viewer.geometry import PLANAR_CONTROLLERS, planar_setup
from backend.viewer.scene import ElbowScene, PlanarArmScene
from backend.viewer.tracks import LiveTrack, Recording, load_recording
from devices.protocol import TelemetryBatch

log = logging.getLogger(__name__)

UPDATE_HZ = 30.0
TRAIL_HZ = 10.0
HAND_TRAIL_S = 3.0  # the hand's trail behind it
REFERENCE_TRAIL_S = 10.0  # the desired path drawn live (longer than one 8 s lap of the simulators' tasks)
RECORDINGS_CACHED = 4
TRACK_IDLE_S = 60.0  # a live track without batches for this long is dropped
LIVE_STATUSES = ("starting", "running", "paused")

# (camera position, look-at) per scene, m: the elbow and the cable arm from the patient's right side (the
# sagittal plane, forward to the right), the end-effector's table from behind and above the patient
CAMERAS = {
    "elbow": ((0.2, -1.3, 0.05), (0.1, 0.0, -0.05)),
    "sagittal": ((0.27, -1.1, -0.12), (0.27, 0.0, -0.27)),
    "horizontal": ((0.0, -0.22, 0.55), (0.0, 0.16, 0.0)),
}


class ViewerError(Exception):
    def __init__(self, status_code: int, detail: str):
        super().__init__(detail)
        self.status_code, self.detail = status_code, detail


@dataclass(frozen=True)
class SessionFacts:
    controller: str
    device_id: str
    params: dict[str, Any]
    status: str
    version: tuple[int, int]  # (last seq, sample count): a recording that grew is read again
    forearm_m: float | None = None  # the patient's forearm-and-hand length, m
    height_m: float | None = None  # the patient's height, m


@dataclass
class Viewer:
    client_id: int
    session_id: str
    key: str
    user: str
    scene: ElbowScene | PlanarArmScene
    recording: Recording | None = None  # set: the viewer replays an ended session
    shown_t: float = 0.0
    trails_at: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)


def connection_query(path: str) -> tuple[str, str, str]:
    """(session, viewer key, user) from the upstream WebSocket's path (``backend.viewer.routes``)."""
    query = parse_qs(urlsplit(path).query)
    return tuple(query.get(name, [""])[0] for name in ("session", "viewer", "user"))  # type: ignore[return-value]


class ViewerService:
    def __init__(self, port: int, sessions: sessionmaker[Session] | None = None,
                 device_model: Callable[[str], Mapping[str, Any] | None] | None = None):
        """``sessions``: the database, to learn each viewer's session and read recordings; ``device_model``:
        a device's ``info.model`` by id (the bus bridge's), for the link lengths the law fills from it."""
        self._sessions = sessions
        self._device_model = device_model
        self._viewers: dict[int, Viewer] = {}
        self._tracks: dict[str, LiveTrack] = {}
        self._last_update: dict[str, float] = {}
        self._recordings: OrderedDict[tuple[str, tuple[int, int]], Recording] = OrderedDict()
        self._lock = threading.Lock()
        self._load_lock = threading.Lock()
        self.server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        self.server.gui.configure_theme(show_share_button=False, show_logo=False)  # sharing would call out
        self.port = self.server.get_port()  # viser moves to the next port when this one is busy
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)

    # ---- connections ----

    def _path_of(self, client: viser.ClientHandle) -> str:
        # viser gives no public access to the connection's URL; the proxy's upstream path carries the session.
        try:
            return self.server._websock_server._live_connections[client.client_id].request.path
        except (AttributeError, KeyError):
            return ""

    def _facts(self, session_id: str) -> SessionFacts | None:
        if self._sessions is None or not session_id.isdigit():
            return None
        with self._sessions() as db:
            row = db.get(TherapySession, int(session_id))
            if row is None:
                return None
            return SessionFacts(row.controller, row.device_id, dict(row.params or {}), row.status,
                                (row.last_seq, row.sample_count), row.patient.forearm_length_m, row.patient.height_m)

    def _model_of(self, device_id: str) -> Mapping[str, Any] | None:
        if self._device_model is None:
            return None
        try:
            return self._device_model(device_id)
        except Exception:  # the bus may be gone: the law's own defaults then
            log.exception("no device model for %s", device_id)
            return None

    def _recording(self, session_id: str, facts: SessionFacts) -> Recording:
        key = (session_id, facts.version)
        with self._load_lock:
            recording = self._recordings.get(key)
            if recording is None:
                assert self._sessions is not None
                with self._sessions() as db:
                    recording = load_recording(db, int(session_id))
                self._recordings[key] = recording
                while len(self._recordings) > RECORDINGS_CACHED:
                    self._recordings.popitem(last=False)
            self._recordings.move_to_end(key)
            return recording

    def _on_connect(self, client: viser.ClientHandle) -> None:
        session_id, key, user = connection_query(self._path_of(client))
        facts = self._facts(session_id)
        title = f"session {session_id}" if session_id else "no session"
        if facts is not None and facts.controller in PLANAR_CONTROLLERS:
            arm, scale = planar_setup(facts.controller, facts.params, self._model_of(facts.device_id))
            scene: ElbowScene | PlanarArmScene = PlanarArmScene(client.scene, arm, scale, title)
            camera = CAMERAS[arm.plane]
        else:
            forearm_m, height_m = (facts.forearm_m, facts.height_m) if facts is not None else (None, None)
            scene, camera = ElbowScene(client.scene, title, forearm_m, height_m), CAMERAS["elbow"]
        client.camera.position, client.camera.look_at = camera
        client.gui.main_panel.minimize()  # the arm is the point; viser's own panel stays one click away
        viewer = Viewer(client.client_id, session_id, key, user, scene)
        if facts is not None and facts.status not in LIVE_STATUSES:
            viewer.recording = self._recording(session_id, facts)
            if len(viewer.recording):
                self._show_recorded(viewer, 0.0, viewer.recording.series)
        with self._lock:
            self._viewers[client.client_id] = viewer
        log.info("viewer client %d %s session %s", client.client_id,
                 "replays" if viewer.recording is not None else "follows", session_id or "-")

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._viewers.pop(client.client_id, None)

    def watching(self, session_id: str) -> int:
        with self._lock:
            return sum(1 for v in self._viewers.values() if v.session_id == session_id)

    # ---- live ----

    def on_batch(self, batch: TelemetryBatch) -> None:
        """Called from the bus thread for every batch; redraws the session's live viewers at most UPDATE_HZ."""
        if not batch.t:
            return
        with self._lock:
            viewers = [v for v in self._viewers.values()
                       if v.session_id == batch.session_id and v.recording is None]
            track = self._tracks.get(batch.session_id)
            if track is None and viewers:
                track = self._tracks[batch.session_id] = LiveTrack()
        if track is None:
            return
        track.append(batch.t, batch.series)
        now = time.monotonic()
        if now - self._last_update.get(batch.session_id, 0.0) < 1.0 / UPDATE_HZ:
            return
        self._last_update[batch.session_id] = now
        self._drop_idle_tracks(now)
        sample = track.latest
        trails = None
        for viewer in viewers:
            try:
                with viewer.lock:
                    viewer.scene.show(sample)
                    if now - viewer.trails_at >= 1.0 / TRAIL_HZ:
                        viewer.trails_at = now
                        trails = trails or (track.window(REFERENCE_TRAIL_S), track.window(HAND_TRAIL_S))
                        viewer.scene.show_trails(*trails)
            except RuntimeError:  # the client left between the look-up and the update: its handles are removed
                continue

    def _drop_idle_tracks(self, now: float) -> None:
        with self._lock:
            watched = {v.session_id for v in self._viewers.values() if v.recording is None}
            for session_id in [s for s in self._tracks if s not in watched
                               and now - self._last_update.get(s, 0.0) > TRACK_IDLE_S]:
                del self._tracks[session_id]

    # ---- replay ----

    def _show_recorded(self, viewer: Viewer, t: float, reference: Mapping | None = None) -> dict[str, float]:
        """The recorded sample at ``t`` and the hand's trail up to it (``reference``: the whole recording's
        columns, to draw the whole desired path once)."""
        recording = viewer.recording
        assert recording is not None
        i = recording.index_at(t)
        sample = recording.sample(i)
        viewer.scene.show(sample)
        viewer.scene.show_trails(reference, recording.window(i, HAND_TRAIL_S))
        viewer.shown_t = float(recording.t[i])
        return sample

    def seek(self, session_id: str, key: str, user: str, t: float) -> tuple[float, float, dict[str, float]]:
        """Show the recorded state at ``t`` (s from the recording's start) in the viewer with this key:
        (time of the sample shown, duration, the sample)."""
        with self._lock:
            viewer = next((v for v in self._viewers.values() if v.key == key and key), None)
        if viewer is None or viewer.session_id != session_id or viewer.user != user:
            raise ViewerError(404, "this 3D view is not connected (yet): wait for it to load, or reload the page")
        if viewer.recording is None:
            raise ViewerError(409, f"session {session_id} is live: its 3D view follows it, there is nothing to replay")
        if not len(viewer.recording):
            raise ViewerError(409, f"session {session_id} has no recorded telemetry to replay")
        with viewer.lock:
            try:
                sample = self._show_recorded(viewer, t)
            except RuntimeError:
                raise ViewerError(404, "this 3D view has just closed") from None
            return viewer.shown_t, viewer.recording.duration, sample

    def close(self) -> None:
        self.server.stop()


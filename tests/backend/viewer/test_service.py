"""The viewer service: each viewer gets the scene of its session's device and follows that session only; an
ended session's viewer replays its recording, moved by the replay route. Viewers are stand-ins for viser's
clients (their scene records what would be sent); the database, the tickets and the routes are real."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from urllib.parse import parse_qs, urlsplit

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select

from backend.db import TelemetryChunk, TherapySession, User, create_db_engine, create_session_factory
from backend.recorder.chunks import encode_chunk
from backend.viewer import service as viewer_service
from backend.viewer.geometry import PlanarArm
from backend.viewer.routes import ticket_claims
from backend.viewer.service import ViewerError, ViewerService
from backend.viewer.tracks import LiveTrack, Recording, load_recording, thin
from devices.protocol import TelemetryBatch
from devices.protocol.columns import MODE_CODES
from tests.backend.helpers import TEST_SECRET

END_EFFECTOR = PlanarArm("horizontal", 0.22815, 0.180)
CABLE_ARM = PlanarArm("sagittal", 0.3441, 0.35002)


class FakeScene:
    """Stands in for a client's viser SceneApi: every ``add_*`` gives a handle whose attributes are its props."""

    def __init__(self) -> None:
        self.nodes: dict[str, SimpleNamespace] = {}

    def set_up_direction(self, direction: str) -> None:
        self.up = direction

    def __getattr__(self, name: str):
        if not name.startswith("add_"):
            raise AttributeError(name)

        def add(node: str, *args, **props) -> SimpleNamespace:
            self.nodes[node] = SimpleNamespace(name=node, args=args, **props)
            return self.nodes[node]

        return add


class FakeClient:
    def __init__(self, client_id: int, path: str):
        self.client_id, self.path = client_id, path
        self.scene = FakeScene()
        self.camera = SimpleNamespace()
        self.gui = SimpleNamespace(main_panel=SimpleNamespace(minimize=lambda: None))


@pytest.fixture
def sessions(db_url: str, demo_clinic):
    engine = create_db_engine(db_url)
    yield create_session_factory(engine)
    engine.dispose()


@pytest.fixture
def service(sessions) -> Iterator[ViewerService]:
    svc = ViewerService(0, sessions, device_model=lambda device_id: None)
    svc._path_of = lambda client: client.path  # the proxy's upstream path, which viser keeps privately
    yield svc
    svc.close()


def new_session(sessions, controller: str, device: str, status: str, params: dict | None = None) -> int:
    with sessions() as db:
        user = db.scalar(select(User).where(User.username == "therapist"))
        patient_id = db.scalar(select(TherapySession.patient_id).limit(1)) or 1
        row = TherapySession(patient_id=patient_id, device_id=device, controller=controller, params=params or {},
                             status=status, created_by_id=user.id)
        db.add(row)
        db.commit()
        return row.id


def therapist_id(sessions) -> int:
    with sessions() as db:
        return db.scalar(select(User.id).where(User.username == "therapist"))


def connect(service: ViewerService, client_id: int, session_id: int, key: str = "", user: int | str = 1) -> FakeClient:
    client = FakeClient(client_id, f"/?session={session_id}&viewer={key or f'key-{client_id}'}&user={user}")
    service._on_connect(client)
    return client


def batch(session_id: int, seq: int, t: float, **values: float) -> TelemetryBatch:
    return TelemetryBatch(session_id=str(session_id), seq=seq, t=[t], series={k: [v] for k, v in values.items()})


def hand(client: FakeClient) -> np.ndarray:
    return np.asarray(client.scene.nodes["/arm2/hand"].position)


def test_each_viewer_follows_the_session_it_watches(service, sessions, monkeypatch):
    monkeypatch.setattr(viewer_service, "UPDATE_HZ", 1e9)  # no rate limit between the test's batches
    a = new_session(sessions, "stiffness_mapping", "end-effector-1", "running")
    b = new_session(sessions, "prescribed_performance", "cable-arm-1", "running")
    c = new_session(sessions, "tpi", "pvsed-1", "running")
    a1, a2, b1, c1 = connect(service, 1, a), connect(service, 2, a), connect(service, 3, b), connect(service, 4, c)
    assert [service.watching(str(s)) for s in (a, b, c)] == [2, 1, 1]
    assert "/arm2/hand" in a1.scene.nodes and "/arm2/hand" in b1.scene.nodes and "/arm/elbow_joint" in c1.scene.nodes
    assert a1.camera.position == viewer_service.CAMERAS["horizontal"][0]
    assert b1.camera.position == viewer_service.CAMERAS["sagittal"][0]

    qa, qb = (0.8, 1.5), (0.3, 1.2)
    service.on_batch(batch(a, 0, 1.0, q_0=qa[0], q_1=qa[1], q_ref_0=0.7, q_ref_1=1.6, mode=0.0))
    service.on_batch(batch(b, 0, 5.0, q_0=qb[0], q_1=qb[1], q_ref_0=0.31, q_ref_1=1.21, bound_0=0.05,
                           bound_1=0.05, mode=2.0))
    service.on_batch(batch(c, 0, 2.0, q_0=0.9, q_ref_0=1.0, stiffness_0=60.0, mode=1.0))
    for client in (a1, a2):
        assert hand(client) == pytest.approx(END_EFFECTOR.joints(*qa)[2])
        assert client.scene.nodes["/arm2/mode_label"].text == "patient in charge"
        assert client.scene.nodes["/arm2/bound"].visible is False
    assert hand(b1) == pytest.approx(CABLE_ARM.joints(*qb)[2])
    assert b1.scene.nodes["/arm2/mode_label"].text == "robot in charge"
    assert b1.scene.nodes["/arm2/bound"].visible is True
    assert c1.scene.nodes["/arm/mode_label"].text == "cooperation"

    # session b moves on: only its viewer follows; a viewer leaving changes nothing for the others
    service.on_batch(batch(b, 1, 5.02, q_0=0.35, q_1=1.1, mode=2.0))
    assert hand(b1) == pytest.approx(CABLE_ARM.joints(0.35, 1.1)[2])
    assert hand(a1) == pytest.approx(END_EFFECTOR.joints(*qa)[2])
    service._on_disconnect(a2)
    service.on_batch(batch(a, 1, 1.02, q_0=0.9, q_1=1.4, mode=1.0))
    assert hand(a1) == pytest.approx(END_EFFECTOR.joints(0.9, 1.4)[2])
    assert hand(a2) == pytest.approx(END_EFFECTOR.joints(*qa)[2])
    assert service.watching(str(a)) == 1


def test_a_live_viewer_draws_the_trails_of_its_session(service, sessions, monkeypatch):
    monkeypatch.setattr(viewer_service, "UPDATE_HZ", 1e9)
    monkeypatch.setattr(viewer_service, "TRAIL_HZ", 1e9)
    a = new_session(sessions, "stiffness_mapping", "end-effector-1", "running")
    client = connect(service, 1, a)
    for i in range(100):  # 4 s of batches at 25 Hz on a circle
        angle = i / 25.0
        service.on_batch(batch(a, i, i / 25.0, q_0=0.8, q_1=1.5, x=0.07 * math.cos(angle),
                               y=0.27 + 0.07 * math.sin(angle), x_ref=0.07 * math.cos(angle + 0.1),
                               y_ref=0.27 + 0.07 * math.sin(angle + 0.1)))
    trail = client.scene.nodes["/arm2/hand_trail"].points
    reference = client.scene.nodes["/arm2/reference_path"].points
    assert len(trail) == pytest.approx(viewer_service.HAND_TRAIL_S * 25, abs=1)  # the last 3 s
    assert len(reference) == 99  # all 4 s (it keeps 10)
    assert trail[-1][1] == pytest.approx([0.07 * math.cos(99 / 25), 0.27 + 0.07 * math.sin(99 / 25), 0.0])
    assert np.allclose(trail[:, :, 2], 0.0)  # on the table


def record_run(sessions, session_id: int, controller: str, seconds: float = 2.0):
    """A short offline run of the law on its simulator written as the recorder writes chunks."""
    from controllers.simulate import run

    result = run(controller, seconds=seconds)
    series = {name: np.asarray(values, float) for name, values in result.series.items()}
    series["mode"] = np.array([MODE_CODES.get(m, math.nan) for m in result.modes], float)
    columns = list(series)
    n, per_batch, per_chunk = len(result.t), 10, 50
    batches = [TelemetryBatch(session_id=str(session_id), seq=k, t=result.t[i:i + per_batch].tolist(),
                              series={c: series[c][i:i + per_batch].tolist() for c in columns})
               for k, i in enumerate(range(0, n, per_batch))]
    with sessions() as db:
        for j in range(0, len(batches), per_chunk):
            run_batches = batches[j:j + per_chunk]
            data, t = encode_chunk(run_batches, columns)
            db.add(TelemetryChunk(session_id=session_id, seq=run_batches[0].seq, last_seq=run_batches[-1].seq,
                                  t0=float(t[0]), t1=float(t[-1]), n_samples=int(t.size), columns=columns, data=data))
        row = db.get(TherapySession, session_id)
        row.sample_count, row.last_seq = n, len(batches) - 1
        db.commit()
    return result, series


def test_an_ended_session_replays_its_recording(service, sessions):
    s = new_session(sessions, "prescribed_performance", "cable-arm-1", "stopped")
    result, series = record_run(sessions, s, "prescribed_performance")
    client = connect(service, 7, s, key="replay-key", user=3)
    viewer = service._viewers[7]
    assert viewer.recording is not None and len(viewer.recording) == pytest.approx(2.0 * 25, abs=2)
    # it opens at the first sample, the whole desired path drawn
    t0_hand = CABLE_ARM.joints(series["q_0"][0], series["q_1"][0])[2]
    assert hand(client) == pytest.approx(t0_hand, abs=1e-6)
    reference = client.scene.nodes["/arm2/reference_path"].points
    assert len(reference) == len(viewer.recording) - 1
    kept = viewer.recording.series
    assert reference[-1][1] == pytest.approx([kept["x_ref"][-1], 0.0, kept["y_ref"][-1]])
    assert kept["x_ref"][-1] == pytest.approx(series["x_ref"][-1], abs=0.01)  # thinned to 25 Hz, up to the end

    t, duration, sample = service.seek(str(s), "replay-key", "3", 1.23)
    assert t <= 1.23 < t + 1 / 25 + 1e-9 and duration == pytest.approx(result.t[-1] - result.t[0], abs=1e-6)
    i = int(np.argmin(np.abs(result.t - result.t[0] - t)))
    assert sample["q_0"] == pytest.approx(series["q_0"][i], rel=1e-6)  # a sample that happened (float32)
    assert hand(client) == pytest.approx(CABLE_ARM.joints(sample["q_0"], sample["q_1"])[2], abs=1e-9)
    assert hand(client)[[0, 2]] == pytest.approx([series["x"][i], series["y"][i]], abs=1e-5)
    trail = client.scene.nodes["/arm2/hand_trail"].points
    assert trail[-1][1] == pytest.approx(hand(client), abs=1e-5)  # the trail ends at the hand
    box = client.scene.nodes["/arm2/bound"].points
    assert box[:, 0, 0].max() - box[:, 0, 0].min() == pytest.approx(2 * sample["bound_0"], rel=1e-5)
    assert service.seek(str(s), "replay-key", "3", 1e6)[0] == pytest.approx(duration)  # past the end: the last

    with pytest.raises(ViewerError) as refused:
        service.seek(str(s), "replay-key", "4", 1.0)  # someone else's viewer
    assert refused.value.status_code == 404
    with pytest.raises(ViewerError) as refused:
        service.seek(str(s + 1), "replay-key", "3", 1.0)  # another session
    assert refused.value.status_code == 404
    live = new_session(sessions, "prescribed_performance", "cable-arm-1", "running")
    connect(service, 8, live, key="live-key", user=3)
    with pytest.raises(ViewerError) as refused:
        service.seek(str(live), "live-key", "3", 1.0)
    assert refused.value.status_code == 409


def test_the_replay_route_moves_the_viewer_of_the_page_that_asked(make_client, sessions, auth_headers, tmp_path: Path):
    client: TestClient = make_client()
    headers = auth_headers(client, "therapist")
    s = new_session(sessions, "stiffness_mapping", "end-effector-1", "stopped")
    _, series = record_run(sessions, s, "stiffness_mapping", seconds=1.5)
    r = client.put(f"/api/v1/sessions/{s}/viewer/replay", json={"viewer": "x", "t": 1.0}, headers=headers)
    assert (r.status_code, r.json()["detail"]) == (404, "This server runs without the 3D viewer: no 3D view is "
                                                        "connected to it")

    svc = ViewerService(0, sessions)
    svc._path_of = lambda c: c.path
    client.app.state.viewer = svc
    try:
        link = client.get(f"/api/v1/sessions/{s}/viewer", headers=headers).json()
        socket = parse_qs(urlsplit(link["url"]).query)["websocket"][0]
        claims = ticket_claims(TEST_SECRET, parse_qs(urlsplit(socket).query)["ticket"][0])
        assert claims == {"session": str(s), "viewer": link["viewer"], "user": str(therapist_id(sessions))}
        r = client.put(f"/api/v1/sessions/{s}/viewer/replay", json={"viewer": link["viewer"], "t": 1.0},
                       headers=headers)
        assert r.status_code == 404 and "not connected" in r.json()["detail"]
        # what the proxy sends upstream (backend.viewer.routes.viewer_socket)
        viewer = FakeClient(1, "/?" + "&".join(f"{k}={v}" for k, v in claims.items()))
        svc._on_connect(viewer)
        r = client.put(f"/api/v1/sessions/{s}/viewer/replay", json={"viewer": link["viewer"], "t": 1.0},
                       headers=headers)
        assert r.status_code == 200, r.text
        frame = r.json()
        assert 0.96 <= frame["t"] <= 1.0 and frame["duration"] == pytest.approx(1.5, abs=0.01)
        assert set(frame["values"]) >= {"q_0", "q_1", "x", "y", "x_ref", "y_ref", "stiffness_0", "mode"}
        assert hand(viewer) == pytest.approx(END_EFFECTOR.joints(frame["values"]["q_0"], frame["values"]["q_1"])[2])
        clinician = auth_headers(client, "clinician")  # another user's page cannot move this viewer
        r = client.put(f"/api/v1/sessions/{s}/viewer/replay", json={"viewer": link["viewer"], "t": 0.5},
                       headers=clinician)
        assert r.status_code == 404
        r = client.put(f"/api/v1/sessions/{s}/viewer/replay", json={"viewer": link["viewer"], "t": -1},
                       headers=headers)
        assert r.status_code == 422
        r = client.put("/api/v1/sessions/999999/viewer/replay", json={"viewer": link["viewer"], "t": 1},
                       headers=headers)
        assert r.status_code == 404
    finally:
        svc.close()


def test_thinning_keeps_one_whole_sample_per_period():
    t = np.arange(0.002, 1.0, 0.002)  # 500 Hz
    keep = thin(t, 25.0)
    assert len(keep) == 25 and np.all(np.diff(np.floor(t[keep] * 25)) == 1)
    assert thin(t[:10], 25.0, previous_bucket=0.0).size == 0  # the bucket was taken in the chunk before
    recording = Recording(t[keep], {"q_0": np.arange(25.0)})
    assert recording.t[0] == 0.0 and recording.index_at(-5) == 0 and recording.index_at(99) == 24
    assert recording.index_at(recording.t[3]) == 3 and recording.index_at(recording.t[3] - 1e-6) == 2
    assert recording.window(10, 0.2)["q_0"].tolist() == [5, 6, 7, 8, 9, 10]


def test_a_recording_is_read_chunk_by_chunk(sessions):
    s = new_session(sessions, "stiffness_mapping", "end-effector-1", "stopped")
    result, series = record_run(sessions, s, "stiffness_mapping", seconds=1.2)
    with sessions() as db:
        recording = load_recording(db, s)
    assert len(recording) == 30 + 1  # one sample per 1/25 s, and the last one
    assert recording.t0 == pytest.approx(result.t[0])
    assert recording.duration == pytest.approx(result.t[-1] - result.t[0])
    first = {k: v[0] for k, v in series.items()}
    assert recording.sample(0)["q_1"] == pytest.approx(first["q_1"], rel=1e-6)
    with sessions() as db:
        assert len(load_recording(db, s + 100)) == 0


def test_a_live_track_keeps_the_recent_samples():
    track = LiveTrack(keep_s=1.0)
    for i in range(100):  # batches every 20 ms: a trail point every other one (25 Hz)
        track.append([i * 0.02], {"x": [float(i)], "y": [0.0], "tpi": [0.5]})
    window = track.window(0.5)
    assert window["x"].tolist() == list(range(74, 100, 2)) and "tpi" not in window
    assert track.latest == {"x": 99.0, "y": 0.0, "tpi": 0.5}
    track.append([0.0], {"x": [5.0]})  # the device clock restarted
    assert track.window(10)["x"].tolist() == [5.0]


def test_the_elbow_replays_too(service, sessions):
    s = new_session(sessions, "tpi", "pvsed-1", "stopped")
    _, series = record_run(sessions, s, "tpi", seconds=1.0)
    client = connect(service, 9, s, key="elbow", user=3)
    t, _, sample = service.seek(str(s), "elbow", "3", 0.8)
    assert 0.76 <= t <= 0.8
    forearm = client.scene.nodes["/arm/affected_forearm"]
    w, _, y, _ = forearm.wxyz  # about +y by π − θ
    assert math.pi - 2 * math.atan2(y, w) == pytest.approx(sample["q_0"], abs=1e-9)
    assert client.scene.nodes["/arm/mode_label"].text.replace(" ", "_") in MODE_CODES


def test_the_elbow_is_drawn_to_the_patients_measures(service, sessions):
    """Forearm and hand as long as the record's forearm length, the upper arm 0.186 of the height (Winter's
    segment proportions); the forearm's far end is that far from the elbow at any angle."""
    from backend.db.models import Patient

    s = new_session(sessions, "tpi", "pvsed-1", "running")
    with sessions() as db:
        patient = db.get(Patient, db.get(TherapySession, s).patient_id)
        forearm_m, height_m = patient.forearm_length_m, patient.height_m
    client = connect(service, 10, s)
    nodes = client.scene.nodes
    assert nodes["/arm/affected_forearm"].height == nodes["/arm/healthy_ghost"].height == forearm_m
    assert nodes["/arm/upper"].height == pytest.approx(0.186 * height_m)
    assert nodes["/arm/upper"].position[2] == pytest.approx(0.186 * height_m / 2)
    theta = 1.2
    viewer = next(iter(service._viewers.values()))
    viewer.scene.show({"q_ref_0": theta, "q_0": theta, "mode": 0.0})
    centre = np.asarray(nodes["/arm/affected_forearm"].position)
    assert np.linalg.norm(centre) == pytest.approx(forearm_m / 2)  # the cylinder's centre, half-way along it
    assert centre[0] > 0  # flexion towards +X

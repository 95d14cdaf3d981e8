"""The device simulators' speed: real-time factor in lockstep, and tick lateness and CPU paced in real time.

Lockstep, per kind (CPU time of this process, moderate patient, device active with a fixed compliant
command): ``model`` drives the device model as the node does each control period (measure, reference,
``physics_rate / rate`` physics steps, sEMG blocks): physics + virtual patient + sEMG synthesis. ``node``
is the whole ``DeviceNode.tick`` with its messages encoded and the command decoded (publication itself is a
no-op). Baseline, measured in the same run: the mock device (no physics) through the same node, so
``node_vs_mock`` says what a simulator costs on top of the node's own bookkeeping.

Paced: each kind as its own ``python -m devices.sim`` process on a real Zenoh router for ``seconds``: first
the PVSED alone (the baseline), then all simulators at once on this machine at normal priority, then all at
once as ``make run`` starts several devices (``REHAB_REALTIME=spread``, ``devices.node.realtime``: SCHED_FIFO where permitted,
spread over every CPU). Each process writes its clock's lateness statistics (how late each control
tick started after its deadline) and its CPU time.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from devices.node.model import Actuation
from devices.node.node import DeviceNode
from devices.protocol import Command, encode
from devices.sim.kinds import SimOptions, build_model

REPO = Path(__file__).resolve().parents[1]
SIMULATORS = ("pvsed", "end_effector", "cable_arm")


def _node(kind: str) -> DeviceNode:
    return DeviceNode(build_model(kind, SimOptions(patient="moderate", seed=0)), f"bench-{kind.replace('_', '-')}",
                      publish=lambda key, payload: None)


def _model_rtf(kind: str, seconds: float) -> float:
    node = _node(kind)
    model, d = node.model, node.description
    actuation = Actuation(motor_torque=(0.0,) * d.dof, stiffness=tuple(d.stiffness_min), compliant=False)
    t0 = time.process_time()
    for _ in range(int(seconds * node.rate_hz)):
        model.measure()
        model.reference()
        for _ in range(node.decimation):
            model.step(actuation, node.dt)
        if node.emg_block:
            model.read_emg(node.emg_block)
    return seconds / (time.process_time() - t0)


def _node_rtf(kind: str, seconds: float) -> float:
    node = _node(kind)
    node.control("activate")
    dof, stiffness = node.dof, list(node.info.stiffness_min)
    t0 = time.process_time()
    for i in range(int(seconds * node.rate_hz)):
        node.tick()
        node.on_command(encode(Command(device_id=node.device_id, seq=i, state_seq=i, motor_torque=[0.0] * dof,
                                       stiffness=stiffness)))
    return seconds / (time.process_time() - t0)


def lockstep(seconds: float = 20.0) -> dict:
    mock = _node_rtf("mock", seconds)
    result: dict = {"simulated_s": seconds, "baseline_mock_node_rtf": round(mock, 1)}
    for kind in SIMULATORS:
        node_rtf = _node_rtf(kind, seconds)
        result[kind] = {"model_rtf": round(_model_rtf(kind, seconds), 1), "node_rtf": round(node_rtf, 1),
                        "node_vs_mock": round(mock / node_rtf, 2)}
    return result


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _paced(kinds: tuple[str, ...], seconds: float, endpoint: str, tmp: Path, realtime: bool = False) -> dict:
    from devices.node import realtime as rt

    env = {**os.environ, rt.ENV: "spread"} if realtime else None
    procs = []
    for kind in kinds:
        stats = tmp / f"{kind}-{len(kinds)}-{realtime}.json"
        cmd = [sys.executable, "-m", "devices.sim", kind, "--id", f"bench-{kind.replace('_', '-')}",
               "--mode", "client", "--connect", endpoint, "--duration-s", str(seconds), "--stats-json", str(stats),
               "--log-level", "WARNING"]
        procs.append((kind, stats, subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                                    env=env)))
    result = {}
    for kind, stats, proc in procs:
        _, err = proc.communicate(timeout=seconds + 60)
        if proc.returncode != 0 or not stats.exists():
            raise RuntimeError(f"simulator {kind} failed ({proc.returncode}): {err.decode()[-2000:]}")
        s = json.loads(stats.read_text())
        result[kind] = {"lateness_p50_ms": round(s["lateness_p50_ms"], 3), "lateness_p99_ms": round(s["lateness_p99_ms"], 3),
                        "lateness_max_ms": round(s["lateness_max_ms"], 3), "lateness_max_at_tick": s["lateness_max_tick"],
                        "late_ticks_pct": round(100.0 * s["late_ticks"] / max(s["ticks"], 1), 2),
                        "overruns": s["overruns"], "cpu_pct_of_one_core": round(100.0 * s["cpu_fraction"], 1)}
    return result


def paced(seconds: float = 60.0) -> dict:
    port = _free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = subprocess.Popen([sys.executable, "-m", "devices.protocol.router", "--listen", endpoint], cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        with tempfile.TemporaryDirectory() as tmp:
            alone = _paced(("pvsed",), seconds, endpoint, Path(tmp))
            together = _paced(SIMULATORS, seconds, endpoint, Path(tmp))
            realtime = _paced(SIMULATORS, seconds, endpoint, Path(tmp), realtime=True)
    finally:
        router.terminate()
        router.wait(10)
    return {"seconds": seconds, "baseline_pvsed_alone": alone["pvsed"], "all_at_once": together,
            "all_at_once_as_make_run_starts_them": realtime,
            "pvsed_p99_together_vs_alone": round(together["pvsed"]["lateness_p99_ms"]
                                                 / max(alone["pvsed"]["lateness_p99_ms"], 1e-6), 2)}

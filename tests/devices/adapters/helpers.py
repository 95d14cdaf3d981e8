"""Shared helpers for the adapter tests: a recording CSV with known values, a real adapter process."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from tests.data import BICEPS_EMG
from tests.devices.node.test_real_processes import REPO, Device, free_port  # noqa: F401  (re-exported for the bus tests)

DATA = BICEPS_EMG
HEADER = ["t", "theta_ref", "theta", "theta_compliant", "theta_motor", "stiffness", "stiffness_setpoint", "K_d",
          "tpi", "mode", "tau_h", "motor_torque", "interaction", "emg_biceps", "emg_triceps"]


def recording(n: int = 50, rate_hz: float = 500.0) -> dict[str, np.ndarray]:
    """Known values for every canonical column, one row per sample at ``rate_hz``."""
    t = np.arange(n) / rate_hz
    phase = 2 * np.pi * 1.5 * t
    return {
        "t": t, "theta_ref": 0.8 + 0.4 * np.sin(phase + 0.3), "theta": 0.7 + 0.5 * np.sin(phase),
        "theta_compliant": 0.7 + 0.45 * np.sin(phase), "theta_motor": 0.72 + 0.5 * np.sin(phase - 0.1),
        "stiffness": 20.0 + 30.0 * t, "stiffness_setpoint": 21.0 + 30.0 * t, "K_d": np.full(n, 40.0),
        "tpi": np.linspace(0.2, 0.9, n), "mode": np.ones(n), "tau_h": 0.1 * np.cos(phase),
        "motor_torque": 0.5 * np.cos(phase), "interaction": 1.5 * np.sin(phase + 1.0),
        "emg_biceps": np.full(n, 0.3), "emg_triceps": np.full(n, 0.1),
    }


def write_csv(path: Path, columns: dict[str, np.ndarray], header: list[str] | None = None,
              comments: tuple[str, ...] = ()) -> Path:
    """Write ``columns`` as a recording CSV; values with repr precision so they read back exactly."""
    names = list(columns)
    lines = [*comments, ",".join(header or names)]
    for row in zip(*(columns[name] for name in names)):
        lines.append(",".join("" if np.isnan(v) else repr(float(v)) for v in row))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def start_adapter(tmp_path: Path, module: str, device_id: str, session, port: int, *args: str) -> Device:
    """Start ``python -m devices.adapters.<module>`` connecting to ``port``; stderr to a log file."""
    log = tmp_path / f"{device_id}.log"
    cmd = [sys.executable, "-m", f"devices.adapters.{module}", *args, "--id", device_id,
           "--connect", f"tcp/127.0.0.1:{port}", "--mode", "peer"]
    proc = subprocess.Popen(cmd, cwd=REPO, env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            stdout=subprocess.DEVNULL, stderr=log.open("w"))
    return Device(session, proc, device_id, log)

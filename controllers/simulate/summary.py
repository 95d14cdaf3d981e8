"""The summary of a recorded session: the numbers a researcher compares with a paper's table.

Keys (SI; per-joint values are lists in joint order, per-axis values in task-axis order x, y):
``duration_s``; ``mean_abs_error`` (rad, |q_ref_i − q_i|); ``mean_stiffness`` and ``mean_stiffness_ref``
(the law's stiffness columns, in their units: see ``devices.protocol.columns``); ``mode_fractions`` (share
of periods per shown mode); ``mean_abs_tau_cmd`` (N·m); on 2-DOF devices ``mean_abs_error_xy`` (m,
|x_ref − x|, |y_ref − y|); for TPI ``mean_tpi``; for PPC ``max_bound_violation`` (m: the largest
|err_i| − bound_i over the session; ≤ 0 means the error never left the bound) and ``mean_jsi``;
``range_of_motion`` (rad, max q_i − min q_i); ``patient_in_charge_share`` (the share of periods shown in
patient-in-charge); ``mean_abs_tau_h`` (N·m, the patient's torque where measured or estimated) and on the
end-effector ``mean_force`` (N, |F| at the handle) — the TPI paper's Table I, per session.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from devices.protocol.columns import MODE_CODES


def _mean(values: np.ndarray) -> float | None:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else None


def _indexed(series: Mapping[str, np.ndarray], prefix: str) -> list[np.ndarray]:
    out, i = [], 0
    while f"{prefix}{i}" in series:
        out.append(np.asarray(series[f"{prefix}{i}"], dtype=float))
        i += 1
    return out


def summarise(series: Mapping[str, np.ndarray], modes: Sequence[str], duration_s: float) -> dict:
    """Summary of one session's columns (``series``: name → (n,) array) and shown modes (n,)."""
    q_ref, q = _indexed(series, "q_ref_"), _indexed(series, "q_")
    summary: dict = {"duration_s": round(duration_s, 6)}
    summary["mean_abs_error"] = [_mean(np.abs(r - a)) for r, a in zip(q_ref, q)]
    summary["mean_stiffness"] = [_mean(k) for k in _indexed(series, "stiffness_")]
    summary["mean_stiffness_ref"] = [_mean(k) for k in _indexed(series, "stiffness_ref_")]
    modes = np.asarray(modes, dtype=object)
    summary["mode_fractions"] = {m: (float(np.mean(modes == m)) if len(modes) else 0.0) for m in MODE_CODES}
    summary["patient_in_charge_share"] = summary["mode_fractions"]["patient_in_charge"]
    summary["mean_abs_tau_cmd"] = [_mean(np.abs(tau)) for tau in _indexed(series, "tau_cmd_")]
    summary["mean_abs_tau_h"] = [_mean(np.abs(tau)) for tau in _indexed(series, "tau_h_")]
    summary["range_of_motion"] = [(float(np.nanmax(a) - np.nanmin(a)) if np.isfinite(a).any() else None) for a in q]
    if "force_x" in series and "force_y" in series:
        summary["mean_force"] = _mean(np.hypot(np.asarray(series["force_x"], dtype=float),
                                               np.asarray(series["force_y"], dtype=float)))
    if "x" in series and "x_ref" in series:
        summary["mean_abs_error_xy"] = [_mean(np.abs(np.asarray(series[f"{a}_ref"]) - np.asarray(series[a])))
                                        for a in ("x", "y")]
    if "tpi" in series:
        summary["mean_tpi"] = _mean(np.asarray(series["tpi"], dtype=float))
    err, bound = _indexed(series, "err_"), _indexed(series, "bound_")
    if err and bound:
        margins = [np.abs(e) - b for e, b in zip(err, bound)]
        finite = np.concatenate([m[np.isfinite(m)] for m in margins])
        summary["max_bound_violation"] = float(finite.max()) if finite.size else None
        summary["mean_jsi"] = _mean(_indexed(series, "jsi_")[0]) if "jsi_0" in series else None
    return summary


def rounded(value, digits: int = 6):
    """``value`` with floats rounded to ``digits`` significant digits, for printing JSON."""
    if isinstance(value, float):
        return value if not math.isfinite(value) or value == 0 else float(f"{value:.{digits}g}")
    if isinstance(value, dict):
        return {k: rounded(v, digits) for k, v in value.items()}
    if isinstance(value, list):
        return [rounded(v, digits) for v in value]
    return value

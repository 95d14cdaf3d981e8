// A finished session's summary (GET /sessions/{id}/summary) as rows a clinician reads: angles in degrees,
// the other values in their recording units (from the controller's columns).

import type { ControllerInfo } from "./types";
import { fmt } from "./units";

export type SessionSummary = Record<string, unknown>;

const DEG = 180 / Math.PI;

function list(v: unknown): Array<number | null> {
  return Array.isArray(v) ? v.map((x) => (typeof x === "number" && Number.isFinite(x) ? x : null)) : [];
}

function joined(values: Array<number | null>, digits: number, unit: string, k = 1): string {
  if (!values.length || values.every((v) => v === null)) return "—";
  return values.map((v) => (v === null ? "—" : fmt(v * k, digits))).join(" / ") + (unit ? ` ${unit}` : "");
}

function unitOf(ctl: ControllerInfo | null, column: string): string {
  return ctl?.columns?.find((c) => c.name === column)?.unit ?? "";
}

/** [label, value] rows; per-joint (or per-axis) values are separated by " / ". */
export function summaryRows(summary: SessionSummary, ctl: ControllerInfo | null): Array<[string, string]> {
  const pct = (v: unknown) => (typeof v === "number" ? `${fmt(v * 100, 1)} %` : "—");
  const rows: Array<[string, string]> = [
    ["Mean tracking error", joined(list(summary.mean_abs_error), 1, "°", DEG)],
    ["Range of motion", joined(list(summary.range_of_motion), 1, "°", DEG)],
    ["Mean applied stiffness", joined(list(summary.mean_stiffness), 2, unitOf(ctl, "stiffness_0"))],
    ["Mean reference stiffness (K_d)", joined(list(summary.mean_stiffness_ref), 2, unitOf(ctl, "stiffness_ref_0"))],
    ["Mean patient torque", joined(list(summary.mean_abs_tau_h), 2, "N·m")],
    ["Mean commanded torque", joined(list(summary.mean_abs_tau_cmd), 2, "N·m")],
    ["Share in patient-in-charge", pct(summary.patient_in_charge_share)],
  ];
  if (typeof summary.mean_force === "number") rows.push(["Mean handle force", `${fmt(summary.mean_force, 2)} N`]);
  if (Array.isArray(summary.mean_abs_error_xy)) rows.push(["Mean handle error x / y", joined(list(summary.mean_abs_error_xy), 1, "mm", 1000)]);
  if (typeof summary.mean_tpi === "number") rows.push(["Mean TPI", fmt(summary.mean_tpi, 2)]);
  if (typeof summary.mean_jsi === "number") rows.push(["Mean JSI φ", fmt(summary.mean_jsi, 2)]);
  if (typeof summary.max_bound_violation === "number")
    rows.push(["Largest bound excess", summary.max_bound_violation <= 0 ? "none: the error stayed inside" : `${fmt(summary.max_bound_violation * 1000, 1)} mm`]);
  return rows;
}

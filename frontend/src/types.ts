// Types of the backend's REST resources and live WebSocket messages (API /api/v1).
// These mirror the backend contract; keep them in one place so a change shows up
// as a type error everywhere it matters.

export type Role = "admin" | "clinician" | "therapist";

/** What a therapist may force on a running session ("auto": the controller decides). */
export type ForcedMode = "auto" | "patient_in_charge" | "cooperation" | "robot_in_charge";
export const FORCED_MODES: readonly ForcedMode[] = ["auto", "patient_in_charge", "cooperation", "robot_in_charge"];

export interface User {
  id: number;
  username: string;
  full_name: string;
  role: Role | string;
}

/** An account as the administrator sees it (GET /users). */
export interface UserAccount extends User {
  is_active: boolean;
  created_at: string;
  /** Set while failed sign-ins lock the account (POST /users/{id}/unlock lifts it). */
  locked_until: string | null;
}

export interface UserCreate {
  username: string;
  full_name?: string;
  role: Role;
  password: string;
}

/** Only the fields sent change (none may be null). */
export interface UserUpdate {
  full_name?: string;
  role?: Role;
  is_active?: boolean;
  password?: string;
}

export interface TokenResponse {
  access_token: string;
  token_type: string;
  /** s until the token expires (renewed by App.scheduleRenewal) */
  expires_in: number;
}

export type AffectedSide = "left" | "right";

export interface Patient {
  id: number;
  code: string;
  full_name: string;
  birth_year: number | null;
  height_m: number;
  mass_kg: number;
  forearm_length_m: number;
  affected_side: AffectedSide;
  notes: string | null;
  created_at: string;
}

export interface PatientCreate {
  code: string;
  full_name: string;
  birth_year?: number | null;
  height_m: number;
  mass_kg: number;
  forearm_length_m: number;
  affected_side: AffectedSide;
  notes?: string | null;
}

export interface Page<T> {
  items: T[];
  total: number;
}

export interface Device {
  device_id: string;
  kind: string;
  /** In the clinic's register (name, location, serial number), or only seen on the bus. */
  registered: boolean;
  name: string;
  location: string;
  serial_number: string;
  notes: string;
  /** Kept on record, but cannot start sessions. */
  retired: boolean;
  online: boolean;
  status: string;
  info: Record<string, unknown> | null;
  /** Is a control runtime serving this device? */
  runtime_online?: boolean;
}

/** Fields of the clinic's record of a device (POST /devices takes them with its id and kind). */
export interface DeviceRecord {
  name: string;
  location: string;
  serial_number: string;
  notes: string;
}

export interface DeviceRegister extends DeviceRecord {
  device_id: string;
  kind: string;
}

export type DeviceUpdate = Partial<DeviceRecord> & { retired?: boolean };

/** One row of the audit log: who did what, when, with the fields changed (before → after). */
export interface AuditEntry {
  id: number;
  at: string;
  /** null: the system did it (e.g. a lockout after failed sign-ins). */
  user_id: number | null;
  action: string;
  entity: string;
  entity_id: string;
  before: Record<string, unknown> | null;
  after: Record<string, unknown> | null;
  client_address: string | null;
}

/** Bounds of each item of an "array" property (a per-axis pair). */
export interface ParamItems {
  type?: "number" | "integer" | Array<string>;
  minimum?: number;
  maximum?: number;
  exclusiveMinimum?: number;
  exclusiveMaximum?: number;
}

/**
 * One property of a controller's parameter JSON Schema (with the custom `unit` key).
 * A per-axis pair (a diagonal matrix such as K_d = diag(35, 10)) is `type: "array"` with
 * `minItems` = `maxItems` = 2, `x-axes` (["x", "y"]), the bounds in `items` (repeated at the
 * top level) and a list `default`; the server takes 2 numbers, or one number for both axes.
 */
export interface ParamProperty {
  type?: "number" | "integer" | "boolean" | "string" | "array" | Array<string>;
  title?: string;
  description?: string;
  default?: unknown;
  minimum?: number;
  maximum?: number;
  exclusiveMinimum?: number;
  exclusiveMaximum?: number;
  enum?: Array<string | number | null>;
  unit?: string;
  /** Form group: "therapy" (set per session), "advanced" (tuning), "model" (filled from patient/device). */
  "x-group"?: string;
  multipleOf?: number;
  /** Of an "array" property: the bounds of each item, its length and the names of its axes. */
  items?: ParamItems;
  minItems?: number;
  maxItems?: number;
  "x-axes"?: string[];
}

export interface ParamsSchema {
  type?: string;
  title?: string;
  properties?: Record<string, ParamProperty>;
  required?: string[];
}

export interface ControllerInfo {
  name: string;
  title: string;
  device_kinds: string[];
  params_schema: ParamsSchema;
  /** Its recording columns with their units (the registry's description). */
  columns?: Array<{ name: string; unit: string; description?: string }>;
}

/** "starting", "running" and "paused" are live; "stopped", "faulted" and "interrupted" (the runtime died under
 * the session; its data is kept) are final. */
export type SessionStatus = "starting" | "running" | "paused" | "stopped" | "faulted" | "interrupted";
export const LIVE_STATUSES: readonly string[] = ["starting", "running", "paused"];

/** GET /sessions/{id}/safety (backend/sessions/schemas.py SafetyState). */
export interface SafetyState {
  device_online: boolean;
  device_status: string;
  device_reason: string;
  runtime_online: boolean;
  runtime_answered: boolean;
  runtime_state: string;
  backend_online: boolean | null;
  supervision: string;
  rate_limited: number;
  saturated: number;
  states_missed: number;
  fault: string;
}

export interface Session {
  id: number;
  patient_id: number;
  patient_code: string;
  device_id: string;
  controller: string;
  params: Record<string, unknown>;
  status: SessionStatus | string;
  /** "local": a therapist at the device; "remote": the dashboard only (pauses if the server is gone). */
  supervision?: "remote" | "local";
  task?: string;
  started_at: string | null;
  stopped_at: string | null;
  sample_count: number;
  /** Not in the original contract; sent by the backend. */
  created_at?: string;
  fault_reason?: string;
  /** The preset version the session started from (null: none), its preset and its number. */
  preset_version_id?: number | null;
  preset_id?: number | null;
  preset_version?: number | null;
}

export interface SessionCreate {
  patient_id: number;
  device_id: string;
  controller: string;
  params: Record<string, unknown>;
  /** "remote" (default): the session pauses when the server is gone 5 s; "local": a therapist is at the device. */
  supervision?: "remote" | "local";
  /** What the patient is asked to do (free text, ≤ 500 characters). */
  task?: string;
  /** Start from this preset version: its params, with `params` over them (or `preset_id`: its newest version). */
  preset_version_id?: number;
  preset_id?: number;
}

export interface Telemetry {
  t: number[];
  /** null = no value at that sample */
  series: Record<string, Array<number | null>>;
  decimated?: boolean;
}

export type EventKind =
  | "started"
  | "stopped"
  | "mode_changed"
  | "params_changed"
  | "safety_stop"
  | "watchdog"
  | "faulted"
  | string;

export interface SessionEvent {
  seq: number;
  /** Device time (s); null when the event has none. */
  t: number | null;
  kind: EventKind;
  message: string;
  data: Record<string, unknown> | null;
}

export interface ViewerInfo {
  url: string;
  /** This page's viewer key: the replay slider moves that viewer (PUT …/viewer/replay). */
  viewer: string;
}

/** What an ended session's 3D view shows after a replay request. */
export interface ReplayFrame {
  /** Time of the sample shown, from the recording's first sample (s). */
  t: number;
  /** Time of the recording's last sample (s). */
  duration: number;
  /** That sample's columns (null where not recorded). */
  values: Record<string, number | null>;
}

// ---- live WebSocket messages (/api/v1/sessions/{id}/live?token=...) ----

export interface LiveTelemetry {
  type: "telemetry";
  seq: number;
  t: number[];
  series: Record<string, number[]>;
  /** The runtime's unix time (s) of the last sample t[n-1], when it published the batch; 0: unknown. */
  wallTime: number;
}

export interface LiveEvent extends SessionEvent {
  type: "event";
}

export interface LiveStatus {
  type: "status";
  status: SessionStatus | string;
}

export type LiveMessage = LiveTelemetry | LiveEvent | LiveStatus;

/** Close codes the live endpoint uses. */
export const CLOSE_BAD_TOKEN = 4401;
export const CLOSE_UNKNOWN_SESSION = 4404;

/**
 * Recording columns of each controller, in recording order (without the time
 * column): the canonical format of devices/protocol/columns.py, mirrored here.
 * Data are SI: angles q_* in rad, handle positions/errors/bounds in m.
 * What the dashboard draws from them is in layouts.ts.
 */
export const CONTROLLER_COLUMNS: Readonly<Record<string, readonly string[]>> = {
  tpi: [
    "q_ref_0", "q_0", "q_cmd_0", "q_motor_0", "stiffness_0", "stiffness_ref_0", "stiffness_measured_0", "tpi", "mode",
    "tau_h_0", "tau_cmd_0", "tau_int_0", "emg_biceps", "emg_triceps",
  ],
  stiffness_mapping: [
    "q_ref_0", "q_ref_1", "q_0", "q_1", "q_cmd_0", "q_cmd_1", "stiffness_0", "stiffness_1", "stiffness_ref_0",
    "stiffness_ref_1", "stiffness_affected_0", "stiffness_affected_1", "share", "mode", "tau_h_0", "tau_h_1",
    "tau_cmd_0", "tau_cmd_1", "x", "y", "x_ref", "y_ref", "x_cmd", "y_cmd", "force_x", "force_y",
    "emg_healthy_biceps_long", "emg_healthy_deltoid_clav", "emg_healthy_triceps_lat", "emg_healthy_deltoid_scap",
    "emg_affected_biceps_long", "emg_affected_deltoid_clav", "emg_affected_triceps_lat", "emg_affected_deltoid_scap",
  ],
  prescribed_performance: [
    "q_ref_0", "q_ref_1", "q_0", "q_1", "q_cmd_0", "q_cmd_1", "stiffness_0", "stiffness_1", "stiffness_ref_0",
    "stiffness_ref_1", "damping_0", "damping_1", "jsi_0", "jsi_1", "err_0", "err_1", "bound_0", "bound_1", "tank",
    "mode", "tau_h_0", "tau_h_1", "tau_cmd_0", "tau_cmd_1", "x", "y", "x_ref", "y_ref", "emg_biceps", "emg_triceps",
    "emg_deltoid_anterior", "emg_deltoid_posterior",
  ],
};

/** An MVC calibration trial of a patient on a device (``/patients/{id}/calibrations``). */
export interface Calibration {
  id: number;
  patient_id: number;
  device_id: string;
  channels: string[];
  duration_s: number;
  status: "running" | "done" | "failed" | string;
  /** Per channel, in the order of `channels` (mV); null until done. */
  mvc_mV: number[] | null;
  error: string;
  created_at: string;
  finished_at: string | null;
}

/** One version of a preset (``/presets/{id}/versions/{version}``): never changed once saved. */
export interface PresetVersion {
  id: number;
  preset_id: number;
  version: number;
  /** The controller's parameters in data units (SI, as the schema states them); left out: the default. */
  params: Record<string, unknown>;
  note: string;
  created_by: string;
  created_at: string;
}

/** A patient's saved parameters for one controller (``/patients/{id}/presets``), with its newest version. */
export interface Preset {
  id: number;
  patient_id: number;
  name: string;
  controller: string;
  archived: boolean;
  created_by: string;
  created_at: string;
  version_count: number;
  latest: PresetVersion;
  /** Only from ``GET /presets/{id}``: every version, oldest first. */
  versions?: PresetVersion[];
}

export interface PresetCreate {
  name: string;
  controller: string;
  params: Record<string, unknown>;
  note?: string;
}

/** The summary numbers a progress chart plots (SI, as ``controllers.simulate.summary`` computes them; null: not measured). */
export interface ProgressSummary {
  /** Mean |q_ref − q| per joint, rad. */
  mean_abs_error: Array<number | null>;
  /** Mean handle error per task axis x, y, m (2-DOF devices; null on the 1-DOF elbow). */
  mean_abs_error_xy: Array<number | null> | null;
  /** Mean applied (K) and reference (K_d) stiffness per joint or axis, in the session's `stiffness_unit`. */
  mean_stiffness: Array<number | null>;
  mean_stiffness_ref: Array<number | null>;
  /** Share of the session in patient-in-charge, 0…1. */
  patient_in_charge_share: number | null;
  /** max q − min q per joint, rad. */
  range_of_motion: Array<number | null>;
}

/** One ended session of a patient (``GET /patients/{id}/progress``). */
export interface ProgressSession {
  id: number;
  started_at: string;
  stopped_at: string | null;
  duration_s: number | null;
  status: "stopped" | "faulted" | "interrupted" | string;
  controller: string;
  device_id: string;
  stiffness_unit: string;
  /** null: no summary was computed for this session. */
  summary: ProgressSummary | null;
}

/** A patient's ended sessions, oldest first (the newest `limit` of `total`). */
export interface PatientProgress {
  patient_id: number;
  items: ProgressSession[];
  total: number;
}

// REST client for the backend (/api/v1). One place turns HTTP failures into an
// ApiError with a message a clinician can act on; 401 on an authenticated call
// triggers `onUnauthorized` (the app sends the user back to /login).

import type {
  AuditEntry,
  Calibration,
  ControllerInfo,
  Device,
  DeviceRegister,
  DeviceUpdate,
  ForcedMode,
  Page,
  Patient,
  PatientCreate,
  PatientProgress,
  Preset,
  PresetCreate,
  PresetVersion,
  SafetyState,
  Session,
  SessionCreate,
  SessionEvent,
  Telemetry,
  TokenResponse,
  User,
  UserAccount,
  UserCreate,
  UserUpdate,
  ReplayFrame,
  ViewerInfo,
} from "./types";

export const API_PREFIX = "/api/v1";

/** A message about one input field, from FastAPI's 422 `loc`. */
export interface FieldError {
  /** Path of the field as FastAPI gave it, without the leading "body"/"query"/"path". */
  path: Array<string | number>;
  /** Last string element of the path: the name of the field. */
  field: string | null;
  message: string;
}

export class ApiError extends Error {
  readonly status: number;
  readonly detail: unknown;
  readonly fieldErrors: FieldError[];

  constructor(status: number, message: string, detail: unknown = null, fieldErrors: FieldError[] = []) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.detail = detail;
    this.fieldErrors = fieldErrors;
  }

  /** Field error message for one field name, if the server named it. */
  fieldMessage(field: string): string | null {
    const hits = this.fieldErrors.filter((e) => e.field === field || e.path.includes(field));
    return hits.length ? hits.map((e) => e.message).join("; ") : null;
  }
}

/** Status 0 stands for "no HTTP answer at all" (network down, server unreachable). */
export const NETWORK_ERROR = 0;

const LOC_ROOTS = new Set(["body", "query", "path", "header", "cookie", "form"]);

/**
 * Field errors in the flattened form `{"errors": [{"field": "params.R_a", "message": ...}]}`
 * that the backend may send beside a string `detail`.
 */
function flatFieldErrors(body: unknown): FieldError[] {
  if (!body || typeof body !== "object" || !Array.isArray((body as { errors?: unknown }).errors)) return [];
  const out: FieldError[] = [];
  for (const item of (body as { errors: unknown[] }).errors) {
    if (!item || typeof item !== "object") continue;
    const rec = item as { field?: unknown; loc?: unknown; message?: unknown; msg?: unknown };
    const raw = Array.isArray(rec.loc)
      ? (rec.loc as Array<string | number>)
      : typeof rec.field === "string"
        ? rec.field.split(".").map((p) => (/^\d+$/.test(p) ? Number(p) : p))
        : [];
    const path = raw.length && typeof raw[0] === "string" && LOC_ROOTS.has(raw[0]) ? raw.slice(1) : raw;
    const strings = path.filter((p): p is string => typeof p === "string");
    const message = typeof rec.message === "string" ? rec.message : typeof rec.msg === "string" ? rec.msg : "is not valid";
    out.push({ path, field: strings.length ? strings[strings.length - 1] : null, message });
  }
  return out;
}

/** Turn a FastAPI error body into a message and field errors. */
export function parseErrorBody(status: number, body: unknown): { message: string; fieldErrors: FieldError[] } {
  const detail = body && typeof body === "object" && "detail" in body ? (body as { detail: unknown }).detail : body;
  if (typeof detail === "string" && detail.trim()) {
    return { message: detail.trim(), fieldErrors: flatFieldErrors(body) };
  }
  if (Array.isArray(detail)) {
    const fieldErrors: FieldError[] = [];
    for (const item of detail) {
      if (!item || typeof item !== "object") continue;
      const rec = item as { loc?: unknown; msg?: unknown };
      const loc = Array.isArray(rec.loc) ? (rec.loc as Array<string | number>) : [];
      const path = loc.length && typeof loc[0] === "string" && LOC_ROOTS.has(loc[0]) ? loc.slice(1) : loc.slice();
      const strings = path.filter((p): p is string => typeof p === "string");
      const field = strings.length ? strings[strings.length - 1] : null;
      const msg = typeof rec.msg === "string" ? rec.msg : "is not valid";
      fieldErrors.push({ path, field, message: msg });
    }
    if (fieldErrors.length) {
      const message = fieldErrors
        .map((e) => (e.path.length ? `${e.path.join(".")}: ${e.message}` : e.message))
        .join("; ");
      return { message, fieldErrors };
    }
  }
  if (detail && typeof detail === "object" && "msg" in detail && typeof (detail as { msg: unknown }).msg === "string") {
    return { message: (detail as { msg: string }).msg, fieldErrors: [] };
  }
  return { message: defaultStatusMessage(status), fieldErrors: [] };
}

export function defaultStatusMessage(status: number): string {
  switch (status) {
    case NETWORK_ERROR:
      return "The server could not be reached";
    case 400:
      return "The request was not accepted";
    case 401:
      return "You are not logged in";
    case 403:
      return "You do not have permission to do this";
    case 404:
      return "Not found";
    case 409:
      return "This conflicts with the current state";
    case 422:
      return "Some values are not valid";
    case 502:
    case 503:
      return "The service is temporarily unavailable";
    case 504:
      return "The device runtime did not answer in time";
    default:
      return status >= 500 ? `The server hit an error (HTTP ${status})` : `The request failed (HTTP ${status})`;
  }
}

/** What a user should do next, by status; pages may pass their own hints. */
export function nextStepHint(status: number): string {
  switch (status) {
    case NETWORK_ERROR:
      return "Check that the backend is running and your network connection, then try again.";
    case 401:
      return "Log in again.";
    case 403:
      return "Ask an administrator for the right role.";
    case 404:
      return "Check the selection, reload the page and try again.";
    case 409:
      return "Reload to see the current state, then try again.";
    case 422:
      return "Correct the highlighted values and try again.";
    case 504:
      return "Check that the device and its control runtime are running, then try again.";
    default:
      return status >= 500 ? "Try again in a moment; if it keeps failing, contact your administrator." : "Try again.";
  }
}

/** A user-facing sentence: what went wrong, then what to do next. */
export function describeError(err: unknown, hints: Partial<Record<number, string>> = {}): string {
  if (err instanceof ApiError) {
    const hint = hints[err.status] ?? nextStepHint(err.status);
    const msg = err.message.replace(/[.\s]+$/, "");
    return hint ? `${msg}. ${hint}` : `${msg}.`;
  }
  if (err instanceof Error && err.name === "AbortError") return "The request was cancelled.";
  const text = err instanceof Error ? err.message : String(err);
  return `Something went wrong: ${text}. Reload the page and try again.`;
}

/** The expiry (ms since the epoch) a JWT states, or null if it cannot be read. */
export function tokenExpiryMs(token: string): number | null {
  const payload = token.split(".")[1];
  if (!payload) return null;
  try {
    const json = atob(payload.replace(/-/g, "+").replace(/_/g, "/").padEnd(Math.ceil(payload.length / 4) * 4, "="));
    const exp = (JSON.parse(json) as { exp?: unknown }).exp;
    return typeof exp === "number" && Number.isFinite(exp) ? exp * 1000 : null;
  } catch {
    return null;
  }
}

/** When to renew a token: halfway to its expiry (at least 5 s from now), or null when it cannot be read. */
export function renewDelayMs(token: string, nowMs: number): number | null {
  const expiry = tokenExpiryMs(token);
  if (expiry === null) return null;
  return Math.max(5_000, (expiry - nowMs) / 2);
}

export interface TokenStore {
  get(): string | null;
  set(token: string): void;
  clear(): void;
}

/** Token storage in localStorage (so bookmarks open in new tabs stay logged in). */
export function browserTokenStore(key = "rehab.token"): TokenStore {
  return {
    get: () => {
      try {
        return localStorage.getItem(key);
      } catch {
        return null;
      }
    },
    set: (t) => {
      try {
        localStorage.setItem(key, t);
      } catch {
        /* storage unavailable: token lives only in memory for this page */
      }
    },
    clear: () => {
      try {
        localStorage.removeItem(key);
      } catch {
        /* ignore */
      }
    },
  };
}

export function memoryTokenStore(initial: string | null = null): TokenStore {
  let token = initial;
  return {
    get: () => token,
    set: (t) => {
      token = t;
    },
    clear: () => {
      token = null;
    },
  };
}

export type Query = Record<string, string | number | boolean | null | undefined>;

export interface RequestOptions {
  query?: Query;
  json?: unknown;
  form?: Record<string, string>;
  /** Send the bearer token and treat 401 as "logged out" (default true). */
  auth?: boolean;
  signal?: AbortSignal;
}

export interface ApiClientOptions {
  tokens: TokenStore;
  baseUrl?: string;
  fetch?: typeof fetch;
  onUnauthorized?: () => void;
}

export function buildQuery(query: Query | undefined): string {
  if (!query) return "";
  const params = new URLSearchParams();
  for (const [k, v] of Object.entries(query)) {
    if (v === undefined || v === null || v === "") continue;
    params.set(k, String(v));
  }
  const s = params.toString();
  return s ? `?${s}` : "";
}

export class ApiClient {
  readonly tokens: TokenStore;
  private readonly baseUrl: string;
  private readonly fetchImpl: typeof fetch;
  private readonly onUnauthorized: () => void;

  constructor(opts: ApiClientOptions) {
    this.tokens = opts.tokens;
    this.baseUrl = opts.baseUrl ?? API_PREFIX;
    // Bind so `fetch` is not called with the client as `this` (browsers reject that).
    const f = opts.fetch ?? globalThis.fetch;
    this.fetchImpl = f.bind(globalThis);
    this.onUnauthorized = opts.onUnauthorized ?? (() => {});
  }

  async request<T>(method: string, path: string, opts: RequestOptions = {}): Promise<T> {
    const auth = opts.auth ?? true;
    const headers: Record<string, string> = { Accept: "application/json" };
    let body: BodyInit | undefined;
    if (opts.form) {
      headers["Content-Type"] = "application/x-www-form-urlencoded";
      body = new URLSearchParams(opts.form).toString();
    } else if (opts.json !== undefined) {
      headers["Content-Type"] = "application/json";
      body = JSON.stringify(opts.json);
    }
    const token = this.tokens.get();
    if (auth && token) headers["Authorization"] = `Bearer ${token}`;

    let res: Response;
    try {
      res = await this.fetchImpl(this.baseUrl + path + buildQuery(opts.query), {
        method,
        headers,
        body,
        signal: opts.signal,
      });
    } catch (e) {
      if (e instanceof Error && e.name === "AbortError") throw e;
      throw new ApiError(NETWORK_ERROR, defaultStatusMessage(NETWORK_ERROR), null);
    }

    const text = await res.text().catch(() => "");
    let data: unknown = null;
    if (text) {
      try {
        data = JSON.parse(text);
      } catch {
        data = text;
      }
    }
    if (!res.ok) {
      const { message, fieldErrors } = parseErrorBody(res.status, data);
      const err = new ApiError(res.status, message, data, fieldErrors);
      if (res.status === 401 && auth) {
        this.tokens.clear();
        this.onUnauthorized();
      }
      throw err;
    }
    return data as T;
  }

  // ---- auth ----
  async login(username: string, password: string): Promise<TokenResponse> {
    const tok = await this.request<TokenResponse>("POST", "/auth/login", {
      form: { username, password },
      auth: false,
    });
    if (!tok || typeof tok.access_token !== "string") {
      throw new ApiError(500, "The server answered the login without a token");
    }
    this.tokens.set(tok.access_token);
    return tok;
  }

  /** Sign the token out on the server (it is refused from then on), then forget it here. */
  async logout(): Promise<void> {
    const token = this.tokens.get();
    this.tokens.clear();
    if (!token) return;
    try {
      await this.fetchImpl(this.baseUrl + "/auth/logout", {
        method: "POST",
        headers: { Authorization: `Bearer ${token}` },
      });
    } catch {
      /* offline: the token still expires by itself */
    }
  }

  /** Trade the current token for a fresh one (the server keeps tokens short-lived). */
  async refresh(): Promise<TokenResponse> {
    const tok = await this.request<TokenResponse>("POST", "/auth/refresh");
    this.tokens.set(tok.access_token);
    return tok;
  }

  me(signal?: AbortSignal): Promise<User> {
    return this.request("GET", "/auth/me", { signal });
  }

  // ---- patients ----
  listPatients(q: { q?: string; offset?: number; limit?: number } = {}, signal?: AbortSignal): Promise<Page<Patient>> {
    return this.request("GET", "/patients", { query: q, signal });
  }
  getPatient(id: number, signal?: AbortSignal): Promise<Patient> {
    return this.request("GET", `/patients/${encodeURIComponent(id)}`, { signal });
  }
  createPatient(p: PatientCreate): Promise<Patient> {
    return this.request("POST", "/patients", { json: p });
  }
  /** The patient's ended sessions with their summary numbers, oldest first (the newest `limit`). */
  getPatientProgress(id: number, q: { offset?: number; limit?: number } = {}, signal?: AbortSignal): Promise<PatientProgress> {
    return this.request("GET", `/patients/${encodeURIComponent(id)}/progress`, { query: q, signal });
  }
  listCalibrations(patientId: number, signal?: AbortSignal): Promise<Calibration[]> {
    return this.request("GET", `/patients/${encodeURIComponent(patientId)}/calibrations`, { signal });
  }
  getCalibration(patientId: number, id: number, signal?: AbortSignal): Promise<Calibration> {
    return this.request("GET", `/patients/${encodeURIComponent(patientId)}/calibrations/${encodeURIComponent(id)}`, { signal });
  }
  /** Start an MVC trial on a device (answered at once, status "running"; poll getCalibration). */
  startCalibration(patientId: number, deviceId: string, durationS: number): Promise<Calibration> {
    return this.request("POST", `/patients/${encodeURIComponent(patientId)}/calibrations`, {
      json: { device_id: deviceId, duration_s: durationS },
    });
  }

  // ---- presets ----
  /** A patient's presets by name, each with its newest version (archived ones left out unless asked for). */
  listPresets(patientId: number, q: { controller?: string; include_archived?: boolean } = {}, signal?: AbortSignal): Promise<Preset[]> {
    return this.request("GET", `/patients/${encodeURIComponent(patientId)}/presets`, { query: q, signal });
  }
  createPreset(patientId: number, p: PresetCreate): Promise<Preset> {
    return this.request("POST", `/patients/${encodeURIComponent(patientId)}/presets`, { json: p });
  }
  /** One preset with every version, oldest first. */
  getPreset(presetId: number, signal?: AbortSignal): Promise<Preset & { versions: PresetVersion[] }> {
    return this.request("GET", `/presets/${encodeURIComponent(presetId)}`, { signal });
  }
  /** Archive a preset (it leaves the lists; no session starts from it) or restore it. */
  setPresetArchived(presetId: number, archived: boolean): Promise<Preset & { versions: PresetVersion[] }> {
    return this.request("PATCH", `/presets/${encodeURIComponent(presetId)}`, { json: { archived } });
  }
  /** A new version of a preset: its complete parameters from now on. */
  addPresetVersion(presetId: number, v: { params: Record<string, unknown>; note?: string }): Promise<PresetVersion> {
    return this.request("POST", `/presets/${encodeURIComponent(presetId)}/versions`, { json: v });
  }

  // ---- users (admin) ----
  listUsers(q: { offset?: number; limit?: number } = {}, signal?: AbortSignal): Promise<Page<UserAccount>> {
    return this.request("GET", "/users", { query: q, signal });
  }
  createUser(u: UserCreate): Promise<UserAccount> {
    return this.request("POST", "/users", { json: u });
  }
  updateUser(id: number, u: UserUpdate): Promise<UserAccount> {
    return this.request("PATCH", `/users/${encodeURIComponent(id)}`, { json: u });
  }
  /** Lift a lockout after failed sign-ins. */
  unlockUser(id: number): Promise<UserAccount> {
    return this.request("POST", `/users/${encodeURIComponent(id)}/unlock`);
  }

  // ---- audit log (admin) ----
  listAudit(q: Query = {}, signal?: AbortSignal): Promise<Page<AuditEntry>> {
    return this.request("GET", "/audit", { query: q, signal });
  }

  // ---- devices & controllers ----
  /** The register merged with the bus's online devices; retired ones only when asked for. */
  listDevices(signal?: AbortSignal, opts: { includeRetired?: boolean } = {}): Promise<Device[]> {
    return this.request("GET", "/devices", { query: { include_retired: opts.includeRetired || undefined }, signal });
  }
  registerDevice(d: DeviceRegister): Promise<Device> {
    return this.request("POST", "/devices", { json: d });
  }
  /** Edit a registered device's record, or retire it / bring it back (admin). */
  updateDevice(deviceId: string, d: DeviceUpdate): Promise<Device> {
    return this.request("PATCH", `/devices/${encodeURIComponent(deviceId)}`, { json: d });
  }
  /** Leave a latched protective stop / E-stop (not in the original contract; the backend has it). */
  resetDevice(deviceId: string): Promise<Device> {
    return this.request("POST", `/devices/${encodeURIComponent(deviceId)}/reset`);
  }
  listControllers(signal?: AbortSignal): Promise<ControllerInfo[]> {
    return this.request("GET", "/controllers", { signal });
  }

  // ---- sessions ----
  listSessions(
    q: { patient_id?: number; controller?: string; status?: string; offset?: number; limit?: number } = {},
    signal?: AbortSignal,
  ): Promise<Page<Session>> {
    return this.request("GET", "/sessions", { query: q, signal });
  }
  getSession(id: number, signal?: AbortSignal): Promise<Session> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}`, { signal });
  }
  createSession(s: SessionCreate): Promise<Session> {
    return this.request("POST", "/sessions", { json: s });
  }
  /** A finished session's numbers (409 while it runs). */
  getSessionSummary(id: number, signal?: AbortSignal): Promise<Record<string, unknown>> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}/summary`, { signal });
  }
  /** The session's canonical recording as CSV text (docs/recording-format.md). */
  exportSessionCsv(id: number, signal?: AbortSignal): Promise<string> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}/export.csv`, { signal });
  }
  stopSession(id: number): Promise<Session> {
    return this.request("POST", `/sessions/${encodeURIComponent(id)}/stop`);
  }
  /** The device's status and the runtime's supervisor counts, now. */
  getSafety(id: number, signal?: AbortSignal): Promise<SafetyState> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}/safety`, { signal });
  }
  /** Pause a running session (the device holds; the session can be resumed). */
  pauseSession(id: number): Promise<Session> {
    return this.request("POST", `/sessions/${encodeURIComponent(id)}/pause`);
  }
  resumeSession(id: number): Promise<Session> {
    return this.request("POST", `/sessions/${encodeURIComponent(id)}/resume`);
  }
  /** Change parameters of the running law; answered once the runtime has them in its loop (its ack). */
  changeSessionParams(id: number, params: Record<string, unknown>): Promise<Session> {
    return this.request("PATCH", `/sessions/${encodeURIComponent(id)}/params`, { json: params });
  }
  /** Force an assistance mode of a running session, or give it back to the controller with "auto". */
  setSessionMode(id: number, mode: ForcedMode): Promise<Session> {
    return this.request("PUT", `/sessions/${encodeURIComponent(id)}/mode`, { json: { mode } });
  }
  /** E-stop: the runtime latches the device's stop first; the session ends faulted. */
  estopSession(id: number): Promise<Session> {
    return this.request("POST", `/sessions/${encodeURIComponent(id)}/estop`);
  }
  /**
   * Recorded telemetry, decimated server-side to `maxPoints`. `start`/`end`
   * (device time, s) narrow the range where the backend supports them.
   */
  getTelemetry(
    id: number,
    opts: { maxPoints?: number; start?: number; end?: number } = {},
    signal?: AbortSignal,
  ): Promise<Telemetry> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}/telemetry`, {
      query: { max_points: opts.maxPoints ?? 2000, start: opts.start, end: opts.end },
      signal,
    });
  }
  getEvents(id: number, signal?: AbortSignal): Promise<SessionEvent[]> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}/events`, { signal });
  }
  getViewer(id: number, signal?: AbortSignal): Promise<ViewerInfo> {
    return this.request("GET", `/sessions/${encodeURIComponent(id)}/viewer`, { signal });
  }
  /** Move an ended session's 3D view (the viewer with this key) to the recorded state at `t` s. */
  replayViewer(id: number, viewer: string, t: number, signal?: AbortSignal): Promise<ReplayFrame> {
    return this.request("PUT", `/sessions/${encodeURIComponent(id)}/viewer/replay`, { json: { viewer, t }, signal });
  }
}

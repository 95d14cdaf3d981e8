// Pure logic of the administrator's pages (no DOM): who may see them, account lockouts,
// the audit log's filters ↔ the page's URL query ↔ the API's query, and before → after diffs.

import type { Query } from "./api";
import type { AuditEntry, Device, DeviceRegister, Role } from "./types";
import { formatDateTime, parseTimestamp } from "./units";

export const ROLES: readonly Role[] = ["admin", "clinician", "therapist"];

export function isAdmin(user: { role: string } | null | undefined): boolean {
  return user?.role === "admin";
}

/** Is the account locked out now (the server refuses sign-ins while `locked_until` lies ahead)? */
export function isLocked(user: { locked_until: string | null }, nowMs: number = Date.now()): boolean {
  const until = parseTimestamp(user.locked_until);
  return until !== null && until.getTime() > nowMs;
}

// ---- devices ----

export type DeviceState = "unregistered" | "retired" | "registered";

export function deviceState(d: Pick<Device, "registered" | "retired">): DeviceState {
  if (!d.registered) return "unregistered";
  return d.retired ? "retired" : "registered";
}

/** What the register form starts with for a device seen on the bus but not registered. */
export function registerPrefill(d: Device): DeviceRegister {
  const said = d.info?.description;
  const reported = typeof said === "string" ? said.trim().slice(0, 200) : "";
  return { device_id: d.device_id, kind: d.kind, name: d.name || reported, location: "", serial_number: "", notes: "" };
}

// ---- audit filters ----

export interface AuditFilters {
  /** An action ("session.set_mode") or, ending in ".", every action of an entity ("user."). */
  action: string;
  /** User id as text ("" for anyone). */
  user: string;
  entity: string;
  entityId: string;
  /** Local calendar days YYYY-MM-DD, both included ("" for open). */
  from: string;
  to: string;
  offset: number;
}

export const EMPTY_AUDIT_FILTERS: AuditFilters = { action: "", user: "", entity: "", entityId: "", from: "", to: "", offset: 0 };

/** Page URL query names of the filters (short, so a bookmarked view reads well). */
const QUERY_KEYS: Array<[keyof AuditFilters, string]> = [
  ["action", "action"],
  ["user", "user"],
  ["entity", "entity"],
  ["entityId", "entity_id"],
  ["from", "from"],
  ["to", "to"],
];

const DAY = /^(\d{4})-(\d{2})-(\d{2})$/;

/** A valid local calendar day "YYYY-MM-DD" as a Date at its local midnight, else null. */
export function parseDay(day: string): Date | null {
  const m = DAY.exec(day);
  if (!m) return null;
  const [y, mo, d] = [Number(m[1]), Number(m[2]), Number(m[3])];
  const date = new Date(y, mo - 1, d);
  return date.getFullYear() === y && date.getMonth() === mo - 1 && date.getDate() === d ? date : null;
}

/** The filters a page URL asks for; anything malformed is dropped rather than sent. */
export function auditFiltersFromQuery(q: URLSearchParams): AuditFilters {
  const f: AuditFilters = { ...EMPTY_AUDIT_FILTERS };
  for (const [key, name] of QUERY_KEYS) {
    const v = (q.get(name) ?? "").trim();
    if (key !== "offset") f[key] = v;
  }
  if (!/^\d+$/.test(f.user)) f.user = "";
  if (!parseDay(f.from)) f.from = "";
  if (!parseDay(f.to)) f.to = "";
  const offset = Number(q.get("offset") ?? 0);
  f.offset = Number.isInteger(offset) && offset > 0 ? offset : 0;
  return f;
}

/** The page URL query of the filters (empty ones left out), the inverse of auditFiltersFromQuery. */
export function auditFiltersToQuery(f: AuditFilters): URLSearchParams {
  const q = new URLSearchParams();
  for (const [key, name] of QUERY_KEYS) {
    const v = String(f[key]).trim();
    if (v) q.set(name, v);
  }
  if (f.offset > 0) q.set("offset", String(f.offset));
  return q;
}

/** What GET /audit is asked: the days become instants with a zone (`to` is included: until its next midnight). */
export function auditApiQuery(f: AuditFilters, limit: number): Query {
  const from = parseDay(f.from);
  const to = parseDay(f.to);
  const until = to ? new Date(to.getFullYear(), to.getMonth(), to.getDate() + 1) : null;
  return {
    action: f.action || undefined,
    user_id: f.user || undefined,
    entity: f.entity || undefined,
    entity_id: f.entityId || undefined,
    since: from ? from.toISOString() : undefined,
    until: until ? until.toISOString() : undefined,
    offset: f.offset || undefined,
    limit,
  };
}

// ---- before → after ----

export interface DiffRow {
  key: string;
  /** Shown values; null where the side has no such field (a creation has no before). */
  before: string | null;
  after: string | null;
}

/** An instant as the backend writes it into the audit log (ISO 8601, with or without a zone). */
const ISO_INSTANT = /^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}(:\d{2}(\.\d+)?)?([zZ]|[+-]\d\d:?\d\d)?$/;

/** One value as the audit table shows it: instants in local time, other text as is, everything else as JSON. */
export function formatValue(v: unknown): string {
  if (v === null || v === undefined) return "—";
  if (typeof v === "string") return v === "" ? "“”" : ISO_INSTANT.test(v) ? formatDateTime(v) : v;
  return JSON.stringify(v);
}

/** The fields of an audit row, in the order the server wrote them (after's first, then before-only ones). */
export function diffRows(before: Record<string, unknown> | null, after: Record<string, unknown> | null): DiffRow[] {
  const keys = [...Object.keys(after ?? {})];
  for (const k of Object.keys(before ?? {})) if (!keys.includes(k)) keys.push(k);
  return keys.map((key) => ({
    key,
    before: before && key in before ? formatValue(before[key]) : null,
    after: after && key in after ? formatValue(after[key]) : null,
  }));
}

/** "role: clinician → therapist; is_active: true → false" in at most `maxLength` characters. */
export function diffSummary(entry: Pick<AuditEntry, "before" | "after">, maxLength = 80): string {
  const parts = diffRows(entry.before, entry.after).map((r) =>
    r.before === null ? `${r.key}: ${r.after}` : r.after === null ? `${r.key}: ${r.before} → (removed)` : `${r.key}: ${r.before} → ${r.after}`,
  );
  const text = parts.join("; ");
  return text.length > maxLength ? text.slice(0, Math.max(0, maxLength - 1)).trimEnd() + "…" : text;
}

/** The entities the backend audits (GET /audit?entity=…). */
export const AUDITED_ENTITIES = ["user", "device", "patient", "preset", "session", "mvc_calibration"] as const;

/** Where the dashboard shows an audited entity, if it has a page for it. */
export function entityHref(entity: string, entityId: string): string | null {
  if (!/^\d+$/.test(entityId)) return null;
  if (entity === "patient") return `/patients/${entityId}`;
  if (entity === "session") return `/sessions/${entityId}`;
  return null;
}

// Controller parameter forms from the controller's JSON Schema: field specs,
// unit display (radians shown in degrees) and validation against the bounds
// before anything is sent. Pure logic; the DOM form lives in pages/sessionNew.ts.

import type { ParamProperty, ParamsSchema } from "./types";
import { RAD_TO_DEG } from "./units";

export type FieldKind = "number" | "integer" | "boolean" | "string" | "enum";

export interface FieldSpec {
  name: string;
  kind: FieldKind;
  label: string;
  description: string;
  /** Unit as shown to the user ("°" for radians). */
  unit: string;
  /** Unit as the schema states it (what is sent). */
  dataUnit: string;
  /** shown value = data value × scale */
  scale: number;
  required: boolean;
  /** Default, minimum and maximum in display units. */
  default: number | string | boolean | null;
  minimum: number | null;
  maximum: number | null;
  exclusiveMinimum: number | null;
  exclusiveMaximum: number | null;
  /** Allowed values of an enum; null stands for "none" (shown as an empty choice). */
  options: Array<string | number | null>;
  /** Form group from the schema's "x-group" ("" when none). */
  group: string;
}

const UNIT_DISPLAY: Record<string, { unit: string; scale: number }> = {
  rad: { unit: "°", scale: RAD_TO_DEG },
  "rad/s": { unit: "°/s", scale: RAD_TO_DEG },
  "rad/s^2": { unit: "°/s²", scale: RAD_TO_DEG },
  deg: { unit: "°", scale: 1 },
  "deg/s": { unit: "°/s", scale: 1 },
};

/**
 * A label from a parameter name when the schema has no title: symbols stay
 * symbols ("R_a_deg" → "R_a", "K_d_min" → "K_d_min", "v_m" → "v_m"), words become
 * words ("stiffness_rate_limit" → "Stiffness rate limit"). The unit is shown apart.
 */
export function humanize(name: string): string {
  const base = name.replace(/_(deg|rad)$/i, "");
  const words = base.split("_").filter(Boolean);
  if (!words.length) return name;
  if (words[0].length <= 2) return base; // a symbol such as R_a, K_d, k1, v_m
  const s = words.join(" ");
  return s.charAt(0).toUpperCase() + s.slice(1);
}

function kindOf(p: ParamProperty): FieldKind {
  if (p.enum && p.enum.length) return "enum";
  const t = Array.isArray(p.type) ? p.type.find((x) => x !== "null") : p.type;
  if (t === "integer") return "integer";
  if (t === "boolean") return "boolean";
  if (t === "string") return "string";
  return "number";
}

function scaled(v: unknown, scale: number): number | null {
  if (typeof v !== "number" || !Number.isFinite(v)) return null;
  return roundDisplay(v * scale, scale === 1 ? 10 : 7);
}

/** Round away float noise (0.1 + 0.2 → 0.3; 2.0943951 rad → 120°). */
export function roundDisplay(v: number, digits = 10): number {
  return Number.parseFloat(v.toPrecision(digits));
}

export function fieldsFromSchema(schema: ParamsSchema | null | undefined): FieldSpec[] {
  const props = schema?.properties ?? {};
  const required = new Set(schema?.required ?? []);
  return Object.entries(props).map(([name, p]) => {
    const kind = kindOf(p);
    const dataUnit = typeof p.unit === "string" ? p.unit : "";
    const disp = kind === "number" || kind === "integer" ? UNIT_DISPLAY[dataUnit] : undefined;
    // integers are never rescaled (a count stays a count)
    const scale = disp && kind === "number" ? disp.scale : 1;
    const unit = disp && kind === "number" ? disp.unit : dataUnit;
    let def: FieldSpec["default"] = null;
    if (kind === "number" || kind === "integer") def = scaled(p.default, scale);
    else if (kind === "boolean") def = typeof p.default === "boolean" ? p.default : false;
    else if (p.default !== undefined && p.default !== null) def = p.default as string | number;
    else if (kind === "enum" && p.enum?.includes(null)) def = null;
    return {
      name,
      kind,
      label: p.title?.trim() || humanize(name),
      description: p.description ?? "",
      unit,
      dataUnit,
      scale,
      required: required.has(name),
      default: def,
      minimum: scaled(p.minimum, scale),
      maximum: scaled(p.maximum, scale),
      exclusiveMinimum: scaled(p.exclusiveMinimum, scale),
      exclusiveMaximum: scaled(p.exclusiveMaximum, scale),
      options: p.enum ?? [],
      group: typeof p["x-group"] === "string" ? p["x-group"] : "",
    };
  });
}

export function withUnit(v: number | string, unit: string): string {
  if (!unit) return String(v);
  return unit === "°" || unit.startsWith("°/") ? `${v}${unit}` : `${v} ${unit}`;
}

/** Human text of the allowed range, e.g. "1–50 °" or "at least 0". */
export function describeBounds(f: FieldSpec): string {
  const lo = f.minimum ?? f.exclusiveMinimum;
  const hi = f.maximum ?? f.exclusiveMaximum;
  if (lo !== null && hi !== null) return `${withUnit(lo, "")}–${withUnit(hi, f.unit)}`;
  if (lo !== null) return `${f.exclusiveMinimum !== null && f.minimum === null ? "above" : "at least"} ${withUnit(lo, f.unit)}`;
  if (hi !== null) return `${f.exclusiveMaximum !== null && f.maximum === null ? "below" : "at most"} ${withUnit(hi, f.unit)}`;
  return "";
}

export type ParamCheck = { ok: true; value: unknown; omit?: boolean } | { ok: false; error: string };

/**
 * Check one input (as typed, in display units) and return the value to send
 * (in data units). Out-of-range values are refused with a message naming the bound.
 */
export function checkParam(f: FieldSpec, raw: string | boolean): ParamCheck {
  if (f.kind === "boolean") return { ok: true, value: Boolean(raw) };
  const text = typeof raw === "string" ? raw.trim() : String(raw);
  if (text === "" && f.kind === "enum" && f.options.includes(null)) return { ok: true, value: null };
  if (text === "") {
    if (f.required) return { ok: false, error: `${f.label} is required.` };
    return { ok: true, value: undefined, omit: true };
  }
  if (f.kind === "string") return { ok: true, value: text };
  if (f.kind === "enum") {
    const opt = f.options.find((o) => o !== null && String(o) === text);
    if (opt === undefined)
      return { ok: false, error: `${f.label} must be one of: ${f.options.filter((o) => o !== null).join(", ")}.` };
    return { ok: true, value: opt };
  }
  const v = Number(text.replace(",", "."));
  if (!Number.isFinite(v)) return { ok: false, error: `${f.label} must be a number.` };
  if (f.kind === "integer" && !Number.isInteger(v)) return { ok: false, error: `${f.label} must be a whole number.` };
  if (f.minimum !== null && v < f.minimum)
    return { ok: false, error: `${f.label} must be at least ${withUnit(f.minimum, f.unit)} (minimum).` };
  if (f.maximum !== null && v > f.maximum)
    return { ok: false, error: `${f.label} must be at most ${withUnit(f.maximum, f.unit)} (maximum).` };
  if (f.exclusiveMinimum !== null && v <= f.exclusiveMinimum)
    return { ok: false, error: `${f.label} must be greater than ${withUnit(f.exclusiveMinimum, f.unit)}.` };
  if (f.exclusiveMaximum !== null && v >= f.exclusiveMaximum)
    return { ok: false, error: `${f.label} must be less than ${withUnit(f.exclusiveMaximum, f.unit)}.` };
  const value = f.scale !== 1 ? v / f.scale : v;
  return { ok: true, value };
}

/** The text an input shows for a field's default ("" when there is none). */
export function defaultText(f: FieldSpec): string | boolean {
  if (f.kind === "boolean") return Boolean(f.default);
  return f.default === null ? "" : String(f.default);
}

/** Is this input still the schema default? (Then it is not sent: the server applies its own default.) */
export function isDefaultInput(f: FieldSpec, raw: string | boolean): boolean {
  if (f.kind === "boolean") return Boolean(raw) === Boolean(f.default);
  const text = typeof raw === "string" ? raw.trim() : String(raw);
  if (f.kind === "number" || f.kind === "integer") {
    if (f.default === null) return text === "";
    const v = Number(text.replace(",", "."));
    return text !== "" && Number.isFinite(v) && v === f.default;
  }
  return text === (f.default === null ? "" : String(f.default));
}

export interface ParamsResult {
  values: Record<string, unknown>;
  errors: Record<string, string>;
}

/**
 * Check a whole form. With `onlyChanged`, values left at the schema default
 * are not returned (required fields always are): the server fills defaults,
 * and "model" parameters left alone are filled from the patient and device.
 */
export function checkParams(
  fields: readonly FieldSpec[],
  raw: Record<string, string | boolean>,
  opts: { onlyChanged?: boolean } = {},
): ParamsResult {
  const values: Record<string, unknown> = {};
  const errors: Record<string, string> = {};
  for (const f of fields) {
    const input = raw[f.name] ?? (f.kind === "boolean" ? Boolean(f.default) : "");
    const r = checkParam(f, input);
    if (!r.ok) errors[f.name] = r.error;
    else if (r.omit) continue;
    else if (opts.onlyChanged && !f.required && isDefaultInput(f, input)) continue;
    else values[f.name] = r.value;
  }
  return { values, errors };
}

export const GROUP_TITLES: Record<string, string> = {
  "": "Parameters",
  therapy: "Therapy",
  advanced: "Advanced tuning",
  model: "Patient and device model",
};

export const GROUP_HINTS: Record<string, string> = {
  therapy: "What you set for each session.",
  advanced: "Controller tuning; leave at the defaults unless you know why.",
  model: "Filled from the patient's record and the device unless you set them here.",
};

/** Fields by group, main groups first ("" / therapy, then advanced, model, others). */
export function groupFields(fields: readonly FieldSpec[]): Array<{ group: string; fields: FieldSpec[] }> {
  const order = ["", "therapy", "advanced", "model"];
  const by = new Map<string, FieldSpec[]>();
  for (const f of fields) {
    const list = by.get(f.group) ?? [];
    list.push(f);
    by.set(f.group, list);
  }
  const rank = (g: string) => (order.includes(g) ? order.indexOf(g) : order.length);
  return [...by.entries()]
    .sort((a, b) => rank(a[0]) - rank(b[0]) || a[0].localeCompare(b[0]))
    .map(([group, fs]) => ({ group, fields: fs }));
}

/** Is a group shown open by default? (The main one, or when it is the only group.) */
export function groupOpenByDefault(group: string, groupCount: number): boolean {
  return group === "" || group === "therapy" || groupCount === 1;
}

/** Schema defaults (data units) under the given values: what the controller actually ran with. */
export function withDefaults(
  schema: ParamsSchema | null | undefined,
  values: Record<string, unknown> | null | undefined,
): Record<string, unknown> {
  const out: Record<string, unknown> = {};
  for (const [k, p] of Object.entries(schema?.properties ?? {})) if (p.default !== undefined) out[k] = p.default;
  return { ...out, ...(values ?? {}) };
}

/** A number shown in display units from a stored data value (e.g. a session's params). */
export function displayParam(f: FieldSpec | undefined, value: unknown): string {
  if (typeof value === "number" && f) return withUnit(roundDisplay(value * f.scale, f.scale === 1 ? 10 : 7), f.unit);
  if (typeof value === "number") return String(roundDisplay(value));
  if (value === null || value === undefined) return "—";
  return typeof value === "object" ? JSON.stringify(value) : String(value);
}

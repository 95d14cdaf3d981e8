// A preset's history: what each version changed from the one before (old → new, in display units) and which
// sessions ran it. Pure logic; the page is pages/preset.ts.

import { displayParam, fieldsFromSchema, withDefaults } from "./params";
import type { ParamsSchema, PresetVersion, Session } from "./types";

/** One parameter that a version changed: its name and label, the values before and after as shown. */
export interface ParamChange {
  name: string;
  label: string;
  before: string;
  after: string;
}

/** Equal stored values: numbers as numbers, a pair as its list (one number stands for every axis), else as JSON. */
export function sameValue(a: unknown, b: unknown): boolean {
  if (a === b) return true;
  if (a == null || b == null) return a == null && b == null;
  if (Array.isArray(a) && typeof b === "number") return a.every((x) => x === b);
  if (Array.isArray(b) && typeof a === "number") return b.every((x) => x === a);
  if (Array.isArray(a) && Array.isArray(b)) return a.length === b.length && a.every((x, i) => sameValue(x, b[i]));
  return JSON.stringify(a) === JSON.stringify(b);
}

/**
 * The parameters whose value differs from `prev` to `next` (a version leaves out those at their default: each
 * side is read with the schema's defaults under it), in the schema's order, then any the schema no longer has.
 * Values are shown as the form shows them (radians in degrees, SI otherwise, with units). `prev` null: the
 * first version, compared with the defaults.
 */
export function diffParams(
  prev: Record<string, unknown> | null,
  next: Record<string, unknown>,
  schema: ParamsSchema | null | undefined,
): ParamChange[] {
  const before = withDefaults(schema, prev ?? {});
  const after = withDefaults(schema, next);
  const fields = fieldsFromSchema(schema);
  const known = new Set(fields.map((f) => f.name));
  const others = [...new Set([...Object.keys(before), ...Object.keys(after)])].filter((n) => !known.has(n)).sort();
  const out: ParamChange[] = [];
  for (const name of [...fields.map((f) => f.name), ...others]) {
    if (sameValue(before[name], after[name])) continue;
    const f = fields.find((x) => x.name === name);
    out.push({ name, label: f?.label ?? name, before: displayParam(f, before[name]), after: displayParam(f, after[name]) });
  }
  return out;
}

/** The sessions of a preset by the version they ran (version number → sessions, as given: newest first). */
export function sessionsByVersion(sessions: readonly Session[], presetId: number): Map<number, Session[]> {
  const out = new Map<number, Session[]>();
  for (const s of sessions) {
    if (s.preset_id !== presetId || s.preset_version == null) continue;
    const list = out.get(s.preset_version) ?? [];
    list.push(s);
    out.set(s.preset_version, list);
  }
  return out;
}

/** Each version with the one before it (null for the first), newest first: the history as the page lists it. */
export function historyOf(versions: readonly PresetVersion[]): Array<{ version: PresetVersion; previous: PresetVersion | null }> {
  const sorted = [...versions].sort((a, b) => a.version - b.version);
  return sorted.map((version, i) => ({ version, previous: i ? sorted[i - 1] : null })).reverse();
}

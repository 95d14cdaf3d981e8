// Presets in the parameter form: a preset version's stored values (data units) shown in the form's inputs
// (display units), and what a session started from a preset sends — only the values that differ from the
// version's. Pure logic; the form lives in pages/sessionNew.ts.

import { defaultText, isDefaultInput, roundDisplay, type FieldSpec, type ParamRaw } from "./params";
import type { Preset } from "./types";

/** The text an input shows for a stored value (data units → display units; a pair: one text per axis). */
export function inputText(f: FieldSpec, value: unknown): ParamRaw {
  const show = (v: unknown) => (typeof v === "number" ? String(roundDisplay(v * f.scale, f.scale === 1 ? 10 : 7)) : v == null ? "" : String(v));
  if (f.kind === "boolean") return Boolean(value);
  if (f.kind === "pair") return f.axes.map((_, i) => show(Array.isArray(value) ? value[i] : value));
  return show(value);
}

/** The form's inputs for a preset's parameters: its values, and the defaults of those it leaves out. */
export function presetInputs(fields: readonly FieldSpec[], params: Record<string, unknown>): Record<string, ParamRaw> {
  const out: Record<string, ParamRaw> = {};
  for (const f of fields) out[f.name] = f.name in params ? inputText(f, params[f.name]) : defaultText(f);
  return out;
}

/** One input's texts, trimmed (a pair: one per axis; a single text stands for every axis). */
function texts(f: FieldSpec, raw: ParamRaw): string[] {
  if (Array.isArray(raw)) return raw.map((t) => String(t).trim());
  return f.kind === "pair" ? f.axes.map(() => String(raw).trim()) : [String(raw).trim()];
}

/** Do two inputs of a field hold the same value? Numbers as numbers ("8" = "8.0"), the rest as text. */
export function sameInput(f: FieldSpec, a: ParamRaw, b: ParamRaw): boolean {
  if (f.kind === "boolean") return Boolean(a) === Boolean(b);
  const xs = texts(f, a);
  const ys = texts(f, b);
  const numeric = f.kind === "number" || f.kind === "integer" || f.kind === "pair";
  const same = (x: string, y: string) =>
    x === y || (numeric && x !== "" && y !== "" && Number(x.replace(",", ".")) === Number(y.replace(",", ".")));
  return xs.length === ys.length && xs.every((x, i) => same(x, ys[i]));
}

/**
 * Should this input be sent? Without a preset: when it is not the schema default (the server applies that).
 * With a preset: when it is not what the form showed for the preset's version (its value, else the
 * default) — the server takes the version's values and puts the sent ones over them.
 */
export function sendsParam(f: FieldSpec, raw: ParamRaw, presetParams: Record<string, unknown> | null): boolean {
  if (f.required) return true;
  if (!presetParams || !(f.name in presetParams)) return !isDefaultInput(f, raw);
  return !sameInput(f, raw, inputText(f, presetParams[f.name]));
}

/** A preset's line in the picker: "Gentle start — v3". */
export function presetLabel(p: Preset): string {
  return `${p.name} — v${p.latest.version}`;
}

/** The newest version: which, who saved it, when, and why ("version 3 · saved … by clinician · wider range"). */
export function versionLine(p: Preset, when: (iso: string) => string): string {
  const v = p.latest;
  return [`version ${v.version}`, `saved ${when(v.created_at)} by ${v.created_by}`, v.note].filter(Boolean).join(" · ");
}

/** The roles that may create and change presets (the backend refuses the others). */
export const MAY_EDIT_PRESETS: ReadonlySet<string> = new Set(["admin", "clinician"]);

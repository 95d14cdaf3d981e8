// The parameter form in the DOM: one field per parameter of a controller's JSON Schema (grouped as the schema
// says), checked while typing and on submit (params.ts), and the server's 422 put next to the field it names.
// The new-session page and the preset page's "New version" build the same form with this.

import type { ApiError, FieldError } from "./api";
import { h } from "./dom";
import {
  axisLabel,
  axisNamed,
  checkParam,
  defaultText,
  describeBounds,
  describeDefault,
  fieldsFromSchema,
  GROUP_HINTS,
  GROUP_TITLES,
  groupFields,
  groupOpenByDefault,
  humanize,
  isDefaultInput,
  type FieldSpec,
  type ParamCheck,
  type ParamRaw,
} from "./params";
import type { ParamsSchema } from "./types";
import { debounce, field, pairField } from "./ui";

type ParamInput = HTMLInputElement | HTMLSelectElement;

/** The inputs of one parameter: a single control, or one number input per axis of a pair. */
interface ParamWidget {
  wrap: HTMLElement;
  inputs: ParamInput[];
  read(): ParamRaw;
  write(v: ParamRaw): void;
  /** `axis` marks one input of a pair; otherwise every input is marked. */
  setError(text: string | null, axis?: number): void;
}

/** A 422's field errors, or its message as one. */
export function errorItems(e: ApiError): FieldError[] {
  return e.fieldErrors.length ? e.fieldErrors : [{ path: [] as Array<string | number>, field: null, message: e.message }];
}

/** A 422's messages in one line ("params.k_max: k_max = 400 is above …; …"), without final stops. */
export function errorMessages(e: ApiError): string {
  return errorItems(e).map((fe) => fe.message.replace(/[.\s]+$/, "")).join("; ");
}

/** Refusals gathered while a form is checked: their texts, and the first input at fault (to focus). */
export function problemList(): { texts: string[]; bad(el: HTMLElement, text: string): void; focusFirst(): void } {
  const texts: string[] = [];
  let first: HTMLElement | null = null;
  return {
    texts,
    bad(el, text) {
      texts.push(text.replace(/[.\s]+$/, ""));
      first = first ?? el;
    },
    focusFirst: () => (first as HTMLElement | null)?.focus(),
  };
}

/** Show a field even when its group is collapsed. */
export function reveal(el: Element): void {
  const d = el.closest("details");
  if (d) d.open = true;
}

export interface ParamForm {
  /** The fields of the schema last built. */
  readonly specs: FieldSpec[];
  /**
   * Build the fields of a schema: the groups to show (open or collapsed), or null when it has no parameter.
   * With `keepTyped`, what was typed in a field of the same name and kind stays.
   */
  build(schema: ParamsSchema | null | undefined, opts?: { keepTyped?: boolean }): Node[] | null;
  /** Put these texts in the inputs (e.g. a preset version's, from presets.presetInputs); errors cleared. */
  fill(inputs: Record<string, ParamRaw>): void;
  resetDefaults(): void;
  /** Drop the checks still pending from typing (before a submit checks every field). */
  cancelPending(): void;
  /**
   * Check every field (each refusal shown at its field and passed to `bad`) and return the values that `sends`
   * keeps, in data units (a pair changed on any axis: whole, as a list).
   */
  read(sends: (spec: FieldSpec, raw: ParamRaw) => boolean, bad: (el: HTMLElement, text: string) => void): Record<string, unknown>;
  /**
   * Put one of a 422's messages next to the parameter it names: by its path (`params.k_max`), else — e.g. the
   * runtime's, under `params` only — next to every parameter its text names. Returns how many fields it marked.
   */
  placeError(fe: FieldError): number;
}

export function paramForm(onCleanup: (fn: () => void) => void): ParamForm {
  let specs: FieldSpec[] = [];
  let fields: Array<{ spec: FieldSpec; f: ParamWidget }> = [];
  // Submitting checks every field at once: a check still pending from typing must not run after it and wipe
  // the server's refusal of the value that was sent.
  const pending: Array<{ cancel(): void }> = [];

  const validateOne = (spec: FieldSpec, f: ParamWidget): ParamCheck => {
    // text a number input cannot hold ("1e", "--2") reads as "": say so instead of taking it for empty
    const bad = f.inputs.findIndex((input) => input instanceof HTMLInputElement && input.type === "number" && input.validity.badInput);
    if (bad >= 0) {
      const pair = spec.kind === "pair";
      const msg = `${pair ? axisLabel(spec, bad) : spec.label} must be a number.`;
      f.setError(msg, pair ? bad : undefined);
      return { ok: false, error: msg, axis: pair ? bad : undefined };
    }
    const r = checkParam(spec, f.read());
    if (r.ok) f.setError(null);
    else f.setError(r.error, r.axis);
    return r;
  };

  /** The input to focus for a refusal: the pair's axis at fault, else the first. */
  const inputFor = (f: ParamWidget, r: ParamCheck): ParamInput => (!r.ok && r.axis !== undefined && f.inputs[r.axis]) || f.inputs[0];

  /** Check while typing (debounced), not on blur: a message appearing on blur
   * shifts the layout under the pointer and makes a click on Start miss. */
  function wire(spec: FieldSpec, f: ParamWidget): ParamWidget {
    const later = debounce(() => validateOne(spec, f), 300);
    pending.push(later);
    const markChanged = () => f.wrap.classList.toggle("changed", !isDefaultInput(spec, f.read()));
    for (const input of f.inputs) {
      input.addEventListener("input", later);
      input.addEventListener("input", markChanged);
      input.addEventListener("change", markChanged);
      if (spec.kind === "boolean" || spec.kind === "enum") input.addEventListener("change", () => validateOne(spec, f));
    }
    onCleanup(later.cancel);
    return f;
  }

  const write = (spec: FieldSpec, f: ParamWidget, raw: ParamRaw) => {
    f.write(raw);
    f.setError(null);
    f.wrap.classList.toggle("changed", !isDefaultInput(spec, raw));
  };

  const mentions = (text: string) =>
    fields.filter((p) => new RegExp(`(^|[^A-Za-z0-9_])${p.spec.name}([^A-Za-z0-9_]|$)`).test(text));

  return {
    get specs() {
      return specs;
    },
    build(schema, opts = {}) {
      const typed = new Map(fields.map(({ spec, f }) => [spec.name, { kind: spec.kind, raw: f.read() }]));
      specs = fieldsFromSchema(schema);
      pending.length = 0; // the old form's fields are gone
      fields = specs.map((spec) => {
        const f = wire(spec, paramWidget(spec));
        const prev = opts.keepTyped ? typed.get(spec.name) : undefined;
        if (prev !== undefined && prev.kind === spec.kind) write(spec, f, prev.raw);
        return { spec, f };
      });
      if (!fields.length) return null;
      const byName = new Map(fields.map((p) => [p.spec.name, p.f]));
      const groups = groupFields(specs);
      return groups.map(({ group, fields: fs }) => {
        const grid = h("div", { class: "grid-2" }, fs.map((s) => byName.get(s.name)!.wrap));
        if (groups.length === 1 && group === "") return grid;
        const hint = GROUP_HINTS[group] ? h("p", { class: "hint" }, GROUP_HINTS[group]) : null;
        const d = h(
          "details",
          { class: "param-group", testid: `param-group-${group || "main"}` },
          h("summary", null, `${GROUP_TITLES[group] ?? humanize(group)} `, h("span", { class: "muted" }, `(${fs.length})`)),
          hint,
          grid,
        );
        d.open = groupOpenByDefault(group, groups.length);
        return d;
      });
    },
    fill(inputs) {
      for (const { spec, f } of fields) write(spec, f, inputs[spec.name] ?? defaultText(spec));
    },
    resetDefaults() {
      for (const { spec, f } of fields) write(spec, f, defaultText(spec));
    },
    cancelPending() {
      for (const check of pending) check.cancel();
    },
    read(sends, bad) {
      const params: Record<string, unknown> = {};
      for (const { spec, f } of fields) {
        const r = validateOne(spec, f);
        if (!r.ok) {
          reveal(f.wrap);
          bad(inputFor(f, r), r.error);
        } else if (!r.omit && sends(spec, f.read())) params[spec.name] = r.value;
      }
      return params;
    },
    placeError(fe) {
      const name = fe.path.find((p) => typeof p === "string" && fields.some((x) => x.spec.name === p));
      const named = fields.filter((p) => p.spec.name === name);
      const at = named.length ? named : mentions(fe.message);
      for (const p of at) {
        p.f.setError(fe.message, axisNamed(p.spec, fe.message));
        reveal(p.f.wrap);
      }
      return at.length;
    },
  };
}

/** Hint under a field: description, allowed range, default, what an empty input means. */
function hintOf(spec: FieldSpec): string {
  const bounds = describeBounds(spec);
  const def = spec.kind === "boolean" ? "" : describeDefault(spec);
  return [
    spec.description,
    bounds ? `Allowed: ${bounds}.` : "",
    def ? `Default: ${def}.` : "",
    spec.nullable && spec.kind !== "enum" ? "Leave empty for none (null)." : "",
  ]
    .filter(Boolean)
    .join(" ");
}

function numberInput(spec: FieldSpec, attrs: { name: string; testid: string; value: string }): HTMLInputElement {
  return h("input", {
    type: "number",
    ...attrs,
    step: spec.kind === "integer" ? "1" : "any",
    min: spec.minimum ?? spec.exclusiveMinimum,
    max: spec.maximum ?? spec.exclusiveMaximum,
    inputmode: spec.kind === "integer" ? "numeric" : "decimal",
    placeholder: spec.nullable ? "none" : null,
    required: spec.required,
  });
}

/** One parameter's field, showing its default. */
function paramWidget(spec: FieldSpec): ParamWidget {
  const testid = `param-${spec.name}`;
  const label = h("span", null, spec.label, h("span", { class: "param-name" }, ` ${spec.name}`));
  if (spec.kind === "pair") {
    const defaults = defaultText(spec) as readonly string[];
    const p = pairField(
      label,
      spec.axes,
      (axis, i) => numberInput(spec, { name: `${spec.name}[${axis}]`, testid: `${testid}-${axis}`, value: defaults[i] ?? "" }),
      { unit: spec.unit || undefined, hint: hintOf(spec) || undefined, testid, accessibleName: spec.label },
    );
    return {
      wrap: p.wrap,
      inputs: p.inputs,
      read: () => p.inputs.map((i) => i.value),
      write: (v) => p.inputs.forEach((input, i) => (input.value = Array.isArray(v) ? String(v[i] ?? "") : String(v))),
      setError: p.setError,
    };
  }
  let input: ParamInput;
  if (spec.kind === "boolean") {
    input = h("input", { type: "checkbox", name: spec.name, testid });
    input.checked = Boolean(spec.default);
  } else if (spec.kind === "enum") {
    input = h(
      "select",
      { name: spec.name, testid },
      spec.options.map((o) =>
        o === null ? h("option", { value: "" }, "— none —") : h("option", { value: String(o) }, String(o).replace(/_/g, " ")),
      ),
    );
    input.value = spec.default === null ? "" : String(spec.default);
  } else if (spec.kind === "string") {
    input = h("input", { type: "text", name: spec.name, testid, value: spec.default === null ? "" : String(spec.default) });
  } else {
    input = numberInput(spec, { name: spec.name, testid, value: spec.default === null ? "" : String(spec.default) });
  }
  const f = field(label, input, { unit: spec.unit || undefined, hint: hintOf(spec) || undefined });
  if (spec.kind === "boolean") f.wrap.classList.add("field-check");
  return {
    wrap: f.wrap,
    inputs: [input],
    read: () => readRaw(input),
    write: (v) => writeRaw(input, Array.isArray(v) ? v.join(", ") : (v as string | boolean)),
    setError: (text) => f.setError(text),
  };
}

function readRaw(input: ParamInput): string | boolean {
  if (input instanceof HTMLInputElement && input.type === "checkbox") return input.checked;
  return input.value;
}

function writeRaw(input: ParamInput, v: string | boolean): void {
  if (input instanceof HTMLInputElement && input.type === "checkbox") input.checked = Boolean(v);
  else input.value = String(v);
}

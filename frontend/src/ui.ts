// Small reusable pieces: labelled fields with error slots, tables, pagers.

import { ApiError, describeError } from "./api";
import { h, uid } from "./dom";
import { LIVE_STATUSES, type Session } from "./types";
import { formatDateTime, formatDuration, sessionDurationSeconds } from "./units";
import { badge } from "./dom";

export interface Field<E extends HTMLElement = HTMLElement> {
  wrap: HTMLDivElement;
  input: E;
  setError(text: string | null): void;
}

/** A label + control + hint + error message, wired with for/aria-describedby/aria-invalid. */
export function field<E extends HTMLInputElement | HTMLSelectElement | HTMLTextAreaElement>(
  labelText: string | Node,
  input: E,
  opts: { hint?: string | Node; unit?: string } = {},
): Field<E> {
  if (!input.id) input.id = uid("field");
  const hintId = `${input.id}-hint`;
  const errId = `${input.id}-error`;
  const err = h("div", { class: "field-error", id: errId, role: "alert" });
  err.hidden = true;
  const hint = opts.hint ? h("div", { class: "hint", id: hintId }, opts.hint) : null;
  const describedBy = [hint ? hintId : null, errId].filter(Boolean).join(" ");
  input.setAttribute("aria-describedby", describedBy);
  const control = opts.unit
    ? h("div", { class: "with-unit" }, input, h("span", { class: "unit", "aria-hidden": "true" }, opts.unit))
    : input;
  const wrap = h("div", { class: "field" }, h("label", { for: input.id }, labelText), control, hint, err);
  return {
    wrap,
    input,
    setError(text) {
      if (text) {
        err.hidden = false;
        err.textContent = text;
        input.setAttribute("aria-invalid", "true");
        wrap.classList.add("has-error");
      } else {
        err.hidden = true;
        err.textContent = "";
        input.removeAttribute("aria-invalid");
        wrap.classList.remove("has-error");
      }
    },
  };
}

export interface PairField {
  wrap: HTMLDivElement;
  /** One input per axis, in the order of the axes. */
  inputs: HTMLInputElement[];
  /** Show (or clear) the field's message; `axis` marks that axis's input only, else all of them. */
  setError(text: string | null, axis?: number): void;
}

/**
 * A labelled group of one number input per axis (a per-axis pair such as a diagonal
 * matrix): "x [ ] y [ ] unit", one hint and one error slot for the group.
 */
export function pairField(
  labelText: string | Node,
  axes: readonly string[],
  makeInput: (axis: string, index: number) => HTMLInputElement,
  opts: { hint?: string | Node; unit?: string; testid?: string; accessibleName?: string } = {},
): PairField {
  const id = uid("pair");
  const labelId = `${id}-label`;
  const hintId = `${id}-hint`;
  const errId = `${id}-error`;
  const err = h("div", { class: "field-error", id: errId, role: "alert" });
  err.hidden = true;
  const hint = opts.hint ? h("div", { class: "hint", id: hintId }, opts.hint) : null;
  const describedBy = [hint ? hintId : null, errId].filter(Boolean).join(" ");
  const inputs = axes.map((axis, i) => {
    const input = makeInput(axis, i);
    if (!input.id) input.id = `${id}-${i}`;
    input.setAttribute("aria-describedby", describedBy);
    if (opts.accessibleName) input.setAttribute("aria-label", `${opts.accessibleName}, ${axis}`);
    return input;
  });
  const row = h(
    "div",
    { class: "pair-inputs" },
    inputs.map((input, i) => h("span", { class: "pair-axis" }, h("label", { for: input.id }, axes[i]), input)),
    opts.unit ? h("span", { class: "unit", "aria-hidden": "true" }, opts.unit) : null,
  );
  const wrap = h(
    "div",
    { class: "field field-pair", role: "group", "aria-labelledby": labelId, testid: opts.testid ?? null },
    h("span", { class: "field-label", id: labelId }, labelText),
    row,
    hint,
    err,
  );
  return {
    wrap,
    inputs,
    setError(text, axis) {
      err.hidden = !text;
      err.textContent = text ?? "";
      wrap.classList.toggle("has-error", !!text);
      inputs.forEach((input, i) => {
        if (text && (axis === undefined || axis === i)) input.setAttribute("aria-invalid", "true");
        else input.removeAttribute("aria-invalid");
      });
    },
  };
}

export function table(
  testid: string,
  caption: string,
  headers: string[],
  rows: Array<Array<Node | string>>,
  empty = "Nothing to show.",
): HTMLElement {
  const t = h(
    "table",
    { class: "table", testid },
    h("caption", { class: "sr-only" }, caption),
    // a column of buttons has no visible heading, but a screen reader still announces one
    h("thead", null, h("tr", null, headers.map((x) => h("th", { scope: "col" }, x || h("span", { class: "sr-only" }, "Actions"))))),
    h(
      "tbody",
      null,
      rows.length
        ? rows.map((r) => h("tr", null, r.map((c) => h("td", null, c))))
        : h("tr", { class: "empty" }, h("td", { colspan: String(headers.length) }, empty)),
    ),
  );
  return h("div", { class: "table-wrap" }, t);
}

/** "Watch live" or "Review", named for a screen reader with the visible words first (WCAG 2.5.3). */
function openLink(s: Session): HTMLElement {
  const text = LIVE_STATUSES.includes(s.status) ? "Watch live" : "Review";
  return h("a", { href: `/sessions/${s.id}`, "aria-label": `${text} session ${s.id}` }, text);
}

/** "Showing 1–50 of 120" with Previous / Next buttons. */
export function pager(total: number, offset: number, limit: number, go: (offset: number) => void): HTMLElement {
  const from = total ? offset + 1 : 0;
  const to = Math.min(total, offset + limit);
  const prev = h("button", { type: "button", class: "btn btn-small", onclick: () => go(Math.max(0, offset - limit)) }, "Previous");
  const next = h("button", { type: "button", class: "btn btn-small", onclick: () => go(offset + limit) }, "Next");
  prev.disabled = offset <= 0;
  next.disabled = offset + limit >= total;
  return h(
    "div",
    { class: "pager" },
    h("span", { class: "muted" }, `Showing ${from}–${to} of ${total}`),
    total > limit ? h("span", { class: "pager-buttons" }, prev, next) : null,
  );
}

export function statusBadge(status: string, testid?: string): HTMLElement {
  return badge(status, status, testid);
}

/** Rows of a session history table (shared by /sessions and /patients/{id}). */
export function sessionRows(items: Session[], showPatient = true): Array<Array<Node | string>> {
  return items.map((s) => {
    const row: Array<Node | string> = [h("a", { href: `/sessions/${s.id}` }, `#${s.id}`)];
    if (showPatient) row.push(h("a", { href: `/patients/${s.patient_id}` }, s.patient_code || `#${s.patient_id}`));
    row.push(
      s.device_id,
      s.controller,
      formatDateTime(s.started_at ?? s.created_at),
      formatDuration(sessionDurationSeconds(s.started_at ?? s.created_at, s.stopped_at)),
      statusBadge(s.status),
      openLink(s),
    );
    return row;
  });
}

export const SESSION_HEADERS_WITH_PATIENT = ["Session", "Patient", "Device", "Controller", "Started", "Duration", "Status", ""];
export const SESSION_HEADERS = ["Session", "Device", "Controller", "Started", "Duration", "Status", ""];

/** Debounce for search boxes. */
export function debounce<A extends unknown[]>(fn: (...a: A) => void, ms: number): ((...a: A) => void) & { cancel(): void } {
  let t: ReturnType<typeof setTimeout> | null = null;
  const d = (...a: A) => {
    if (t) clearTimeout(t);
    t = setTimeout(() => {
      t = null;
      fn(...a);
    }, ms);
  };
  d.cancel = () => {
    if (t) clearTimeout(t);
    t = null;
  };
  return d;
}

export function facts(rows: Array<[string, Node | string]>, testid?: string): HTMLElement {
  return h(
    "dl",
    { class: "facts", testid: testid ?? null },
    rows.map(([k, v]) => h("div", { class: "fact" }, h("dt", null, k), h("dd", null, v))),
  );
}


/**
 * A button that asks before it acts: its click shows the question with Confirm and Cancel (`confirmAsk`);
 * Confirm runs `act`. Test ids: `testid` (the button) and `testid-confirm`.
 */
export function confirmButton(opts: {
  label: string;
  question: string;
  confirmLabel: string;
  testid: string;
  danger?: boolean;
  act: () => Promise<void>;
}): HTMLElement {
  const open = h("button", { type: "button", class: "btn", testid: opts.testid }, opts.label);
  const ask = confirmAsk({
    text: opts.question,
    confirmLabel: opts.confirmLabel,
    testid: opts.testid,
    danger: opts.danger,
    onConfirm: opts.act,
    onCancel: () => {
      ask.el.hidden = true;
      open.hidden = false;
      open.focus();
    },
  });
  delete ask.el.dataset.testid; // the button carries the test id
  ask.el.hidden = true;
  open.addEventListener("click", () => {
    ask.el.hidden = false;
    open.hidden = true;
    ask.focus();
  });
  return h("div", { class: "confirm" }, open, ask.el);
}

/**
 * Put the server's messages about named fields next to those fields (FastAPI's 422, or a flat `errors` list);
 * true if any was shown. Messages about fields the form does not have are left to the caller.
 */
export function showFieldErrors(err: unknown, fields: Record<string, Field>): boolean {
  if (!(err instanceof ApiError)) return false;
  let shown = false;
  for (const fe of err.fieldErrors) {
    if (fe.field && fields[fe.field]) {
      fields[fe.field].setError(fe.message);
      shown = true;
    }
  }
  return shown;
}

/** A failed save: the server's messages next to the fields it named, else its message in the form's box. */
export function showSaveError(
  err: unknown,
  fields: Record<string, Field>,
  msg: { error(text: string): void },
  hints: Partial<Record<number, string>> = {},
): void {
  if (showFieldErrors(err, fields)) msg.error("The server refused some values: correct the highlighted fields and try again.");
  else msg.error(describeError(err, hints));
}

/** A two-step action: the question with Confirm / Cancel buttons (Cancel has the focus when it opens). */
export function confirmAsk(opts: {
  text: string;
  confirmLabel: string;
  testid: string;
  /** The Confirm button in the danger colour (default). */
  danger?: boolean;
  onConfirm: () => void | Promise<void>;
  onCancel: () => void;
}): { el: HTMLElement; focus(): void } {
  const ok = h("button", { type: "button", class: `btn btn-small${opts.danger === false ? "" : " btn-danger"}`, testid: `${opts.testid}-confirm` }, opts.confirmLabel);
  const cancel = h("button", { type: "button", class: "btn btn-small", testid: `${opts.testid}-cancel`, onclick: opts.onCancel }, "Cancel");
  ok.addEventListener("click", async () => {
    ok.disabled = true;
    try {
      await opts.onConfirm();
    } finally {
      ok.disabled = false;
    }
  });
  const el = h(
    "div",
    { class: "msg msg-info reset-ask", role: "group", "aria-label": opts.confirmLabel, testid: opts.testid },
    h("p", null, opts.text),
    h("div", { class: "actions" }, ok, cancel),
  );
  return { el, focus: () => cancel.focus() };
}

/**
 * A form in a card: title, fields (in the two-column grid), message, Save and Cancel. `onSubmit` runs after the
 * previous messages are cleared; the submit button is disabled while it runs.
 */
export function formCard(opts: {
  title: string;
  fields: Record<string, Field>;
  msg: { el: HTMLElement; clear(): void };
  submitLabel: string;
  testid: string;
  onCancel: () => void;
  onSubmit: () => Promise<void>;
}): HTMLFormElement {
  const titleId = uid("form-title");
  const submit = h("button", { type: "submit", class: "btn btn-primary", testid: `${opts.testid}-save` }, opts.submitLabel);
  const form = h(
    "form",
    { class: "card form-grid", novalidate: true, "aria-labelledby": titleId, testid: opts.testid },
    h("h2", { id: titleId }, opts.title),
    h("div", { class: "grid-2" }, Object.values(opts.fields).map((f) => f.wrap)),
    opts.msg.el,
    h("div", { class: "actions" }, submit, h("button", { type: "button", class: "btn", onclick: opts.onCancel }, "Cancel")),
  );
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    opts.msg.clear();
    Object.values(opts.fields).forEach((f) => f.setError(null));
    submit.disabled = true;
    try {
      await opts.onSubmit();
    } finally {
      submit.disabled = false;
    }
  });
  return form;
}

// The live page's parameter panel: the controller's parameter form (the new-session page's) filled with the
// running session's values. Changed values are checked before they are sent and are marked pending until the
// runtime acknowledges them, which is what the PATCH waits for. A refusal is shown at its field. A change made
// from another browser arrives as a `params_changed` event and refills the form unless it is being edited.

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, messageBox } from "../dom";
import { errorItems, errorMessages, paramForm, problemList } from "../paramForm";
import { presetInputs, sendsParam } from "../presets";
import { diffParams } from "../presetVersions";
import type { ControllerInfo, Session, SessionEvent } from "../types";

export interface LiveParamsPanel {
  el: HTMLElement;
  /** A live event: a `params_changed` one updates the values the form compares with. */
  event(e: SessionEvent): void;
}

export function liveParamsPanel(session: Session, ctl: ControllerInfo | null, ctx: PageContext, mayChange: boolean): LiveParamsPanel {
  const schema = ctl?.params_schema;
  let current: Record<string, unknown> = { ...session.params };
  let edited = false;
  let sending = false;
  const params = paramForm(ctx.onCleanup);
  const groups = params.build(schema);
  const fillCurrent = () => {
    params.fill(presetInputs(params.specs, current));
    edited = false;
  };
  fillCurrent();

  const apply = h("button", { type: "submit", class: "btn btn-primary", testid: "live-params-apply" }, "Apply to the session");
  const revert = h("button", { type: "button", class: "btn", testid: "live-params-revert" }, "Back to the running values");
  const msg = messageBox("live-params-msg");
  const form = h(
    "form",
    { class: "live-params-form", novalidate: true, testid: "live-params-form" },
    h("fieldset", { class: "params", testid: "params-form", disabled: !mayChange }, h("legend", null, "Parameters of the running controller"),
      groups ?? h("p", { class: "muted" }, "This controller has no parameters.")),
    msg.el,
    mayChange
      ? h("div", { class: "actions" }, apply, revert,
          h("span", { class: "hint" }, "Only the values you change are sent; the controller ramps to them. Each change is recorded and audited."))
      : h("p", { class: "muted" }, "Clinicians and therapists may change parameters."),
  );
  form.addEventListener("input", () => (edited = true));
  form.addEventListener("change", () => (edited = true));
  revert.addEventListener("click", () => {
    fillCurrent();
    msg.clear();
  });

  const markPending = (names: string[], on: boolean) => {
    for (const name of names) form.querySelector(`[data-testid="param-${name}"]`)?.closest(".field")?.classList.toggle("pending", on);
  };

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    if (sending) return;
    params.cancelPending();
    msg.clear();
    const problems = problemList();
    // the values that differ from the running ones (the registry's schemas mark no parameter required)
    const changes = params.read((spec, raw) => sendsParam(spec, raw, current), problems.bad);
    if (problems.texts.length) {
      msg.error(`Not sent: ${problems.texts.join("; ")}. Correct the highlighted fields, then apply again.`);
      problems.focusFirst();
      return;
    }
    const names = Object.keys(changes);
    if (!names.length) {
      msg.info("Nothing to send: every parameter is at the session's running value.");
      return;
    }
    const described = diffParams(current, { ...current, ...changes }, schema).map((c) => `${c.label} ${c.before} → ${c.after}`).join("; ");
    sending = true;
    apply.disabled = true;
    markPending(names, true);
    msg.info(`Pending: ${described}. Waiting for the runtime to acknowledge…`);
    try {
      const s = await ctx.app.api.changeSessionParams(session.id, changes);
      if (ctx.signal.aborted) return;
      current = { ...s.params };
      fillCurrent();
      msg.info(`Applied: ${described} (acknowledged by the runtime).`);
    } catch (e) {
      if (ctx.signal.aborted) return;
      const placed = e instanceof ApiError && e.status === 422 ? errorItems(e).reduce((n, fe) => n + params.placeError(fe), 0) : 0;
      if (placed) {
        msg.error(`Not applied: ${errorMessages(e as ApiError)}. Correct the highlighted field and apply again; the session keeps its running values.`);
        (form.querySelector("[aria-invalid=true]") as HTMLElement | null)?.focus();
      } else {
        msg.error(`Not applied. ${describeError(e, {
          409: "The session is no longer running: nothing was changed.",
          504: "The runtime did not answer in time, so the change may or may not be in effect: watch the events for “parameters changed” before applying again.",
        })}`);
      }
    } finally {
      sending = false;
      apply.disabled = false;
      markPending(names, false);
    }
  });

  const el = h(
    "details",
    { class: "card live-params", testid: "live-params" },
    h("summary", null, h("h2", null, "Parameters")),
    form,
  );
  return {
    el,
    event(e) {
      if (e.kind !== "params_changed" || !e.data) return;
      const after = e.data["after"];
      if (!after || typeof after !== "object") return;
      current = { ...current, ...(after as Record<string, unknown>) };
      if (sending) return; // this browser's own change: its answer refills the form
      if (edited) msg.info("Another user changed parameters meanwhile (see the events): “Back to the running values” shows them.");
      else fillCurrent();
    },
  };
}

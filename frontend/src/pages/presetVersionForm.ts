// "New version" of a preset: the controller's parameter form (the new-session page's), filled with the newest
// version; checked before it is sent, and the server's refusal (e.g. a device limit) shown at its field.

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, messageBox } from "../dom";
import { errorItems, errorMessages, paramForm, problemList } from "../paramForm";
import { presetInputs, sendsParam } from "../presets";
import { diffParams } from "../presetVersions";
import type { ControllerInfo, Preset, PresetVersion } from "../types";
import { field } from "../ui";

export function newVersionForm(
  preset: Preset,
  controller: ControllerInfo | undefined,
  ctx: PageContext,
  onSaved: (v: PresetVersion) => void,
): HTMLElement {
  const schema = controller?.params_schema;
  const latest = preset.latest;
  const params = paramForm(ctx.onCleanup);
  const groups = params.build(schema);
  const fillLatest = () => params.fill(presetInputs(params.specs, latest.params));
  fillLatest();

  const note = h("input", { type: "text", id: "pv-note", maxlength: "2000", autocomplete: "off", testid: "preset-version-note-input" });
  const noteField = field("Note", note, { hint: "Why this change; shown with the version." });
  const save = h("button", { type: "submit", class: "btn btn-primary", testid: "preset-version-save" }, `Save as version ${latest.version + 1}`);
  const msg = messageBox("preset-version-msg");

  const form = h(
    "form",
    { class: "preset-version-form", novalidate: true, testid: "preset-version-form" },
    h("fieldset", { class: "params", testid: "params-form" }, h("legend", null, "Parameters"),
      groups ?? h("p", { class: "muted" }, controller ? "This controller has no parameters." : `The controller ${preset.controller} is not available.`)),
    noteField.wrap,
    msg.el,
    h(
      "div",
      { class: "actions" },
      save,
      h("button", { type: "button", class: "btn", onclick: fillLatest }, `Back to version ${latest.version}`),
      h("span", { class: "hint" }, "Earlier versions stay as they were; sessions keep the version they ran."),
    ),
  );

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    params.cancelPending();
    msg.clear();
    const problems = problemList();
    // a version is the preset's complete parameters; those at their default are left out (the server applies it)
    const values = params.read((spec, raw) => sendsParam(spec, raw, null), problems.bad);
    if (problems.texts.length) {
      msg.error(`Not saved: ${problems.texts.join("; ")}. Correct the highlighted fields, then save again.`);
      problems.focusFirst();
      return;
    }
    if (!diffParams(latest.params, values, schema).length) {
      msg.error(`Not saved: every parameter is as in version ${latest.version}. Change a value first.`);
      return;
    }
    save.disabled = true;
    try {
      const v = await ctx.app.api.addPresetVersion(preset.id, { params: values, note: note.value.trim() });
      onSaved(v);
    } catch (e) {
      if (ctx.signal.aborted) return;
      const placed = e instanceof ApiError && e.status === 422 ? errorItems(e).reduce((n, fe) => n + params.placeError(fe), 0) : 0;
      if (placed) {
        msg.error(`Not saved: the server refused a value (${errorMessages(e as ApiError)}). Correct the highlighted field and save again.`);
        (form.querySelector("[aria-invalid=true]") as HTMLElement | null)?.focus();
      } else msg.error(`Not saved. ${describeError(e, { 409: "Reload the page: it may have been archived meanwhile." })}`);
    } finally {
      save.disabled = false;
    }
  });
  return form;
}

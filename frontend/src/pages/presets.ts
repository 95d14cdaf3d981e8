// The patient page's presets card: the patient's saved controller parameters, each with its newest version.
// Presets are made on the new-session page ("Save as preset"); a session started from one records its version.

import type { PageContext } from "../app";
import { describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import { MAY_EDIT_PRESETS } from "../presets";
import type { Patient } from "../types";
import { table } from "../ui";
import { formatDateTime } from "../units";

export function presetsSection(patient: Patient, ctx: PageContext): HTMLElement {
  const msg = messageBox("presets-error");
  const list = h("div", { class: "list-area" }, h("p", { class: "loading" }, "Loading presets…"));
  const howTo = MAY_EDIT_PRESETS.has(ctx.app.user?.role ?? "")
    ? "Save one from the new-session page (“Save these parameters as a preset…”)."
    : "Clinicians save them from the new-session page.";

  const load = async () => {
    try {
      const rows = await ctx.app.api.listPresets(patient.id, {}, ctx.signal);
      msg.clear();
      setChildren(
        list,
        table(
          "presets-table",
          `Presets of ${patient.code}`,
          ["Name", "Controller", "Versions", "Newest version", "Note"],
          rows.map((p) => [
            p.name,
            p.controller,
            String(p.version_count),
            `v${p.latest.version}, ${formatDateTime(p.latest.created_at)} by ${p.latest.created_by}`,
            p.latest.note || "—",
          ]),
          `No presets yet. ${howTo}`,
        ),
      );
    } catch (e) {
      if (ctx.signal.aborted) return;
      setChildren(list);
      msg.error(`Could not load the presets. ${describeError(e)}`);
    }
  };

  void load();
  return h(
    "section",
    { class: "card", "aria-labelledby": "pt-presets", testid: "presets" },
    h("h2", { id: "pt-presets" }, "Presets"),
    h("p", { class: "muted" }, "Saved controller parameters; every change is a new version, and each session keeps the version it ran."),
    msg.el,
    list,
  );
}

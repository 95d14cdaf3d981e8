// The patient page's presets card: the patient's saved controller parameters, each with its newest version and
// a link to its page (versions, what each changed, new version, archive). Archived ones only on request.
// Presets are made on the new-session page ("Save as preset"); a session started from one records its version.

import type { PageContext } from "../app";
import { describeError } from "../api";
import { badge, h, messageBox, setChildren } from "../dom";
import { MAY_EDIT_PRESETS } from "../presets";
import type { Patient } from "../types";
import { table } from "../ui";
import { formatDateTime } from "../units";

export function presetsSection(patient: Patient, ctx: PageContext): HTMLElement {
  const msg = messageBox("presets-error");
  const list = h("div", { class: "list-area" }, h("p", { class: "loading" }, "Loading presets…"));
  const showArchived = h("input", { type: "checkbox", id: "pt-presets-archived", testid: "presets-show-archived" });
  const mayEdit = MAY_EDIT_PRESETS.has(ctx.app.user?.role ?? "");
  const howTo = mayEdit
    ? "Save one from the new-session page (“Save these parameters as a preset…”)."
    : "Clinicians save them from the new-session page.";

  const load = async () => {
    try {
      const rows = await ctx.app.api.listPresets(patient.id, { include_archived: showArchived.checked }, ctx.signal);
      msg.clear();
      setChildren(
        list,
        table(
          "presets-table",
          `Presets of ${patient.code}`,
          ["Name", "Controller", "Status", "Versions", "Newest version", "Note"],
          rows.map((p) => [
            h("a", { href: `/presets/${p.id}`, testid: `preset-link-${p.id}` }, p.name),
            p.controller,
            badge(p.archived ? "archived" : "active", p.archived ? "archived" : "active"),
            String(p.version_count),
            `v${p.latest.version}, ${formatDateTime(p.latest.created_at)} by ${p.latest.created_by}`,
            p.latest.note || "—",
          ]),
          showArchived.checked ? `No presets yet. ${howTo}` : `No active presets. ${howTo}`,
        ),
      );
    } catch (e) {
      if (ctx.signal.aborted) return;
      setChildren(list);
      msg.error(`Could not load the presets. ${describeError(e)}`);
    }
  };
  showArchived.addEventListener("change", () => void load());

  void load();
  return h(
    "section",
    { class: "card", "aria-labelledby": "pt-presets", testid: "presets" },
    h("h2", { id: "pt-presets" }, "Presets"),
    h(
      "p",
      { class: "muted" },
      "Saved controller parameters; every change is a new version, and each session keeps the version it ran. ",
      mayEdit ? "Open a preset to see its versions, add one, or archive it." : "Open a preset to see its versions.",
    ),
    h("label", { class: "show-archived", for: showArchived.id }, showArchived, "Show archived presets"),
    msg.el,
    list,
  );
}

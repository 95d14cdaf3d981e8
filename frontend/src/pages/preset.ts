// One preset (/presets/{id}): its versions with what each changed and the sessions that ran it; for clinicians
// and administrators also a new version and archive / restore (therapists read the history only).

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { badge, h, messageBox, setChildren } from "../dom";
import { MAY_EDIT_PRESETS } from "../presets";
import { sessionsByVersion } from "../presetVersions";
import type { ControllerInfo, Patient, Preset, PresetVersion, Session } from "../types";
import { confirmButton, facts } from "../ui";
import { formatDateTime } from "../units";
import { presetHistory } from "./presetHistory";
import { newVersionForm } from "./presetVersionForm";

/** The session list's largest page: the history names the sessions among the patient's newest this many. */
const SESSIONS_LIMIT = 500;

type PresetDetail = Preset & { versions: PresetVersion[] };

/** `notice`: said in the page's message area once it is drawn (after a change, which draws it anew). */
export async function presetPage(root: HTMLElement, ctx: PageContext, notice = ""): Promise<void> {
  const id = Number(ctx.params.id);
  const api = ctx.app.api;
  ctx.setTitle(`Preset ${id}`);
  const msg = messageBox("preset-msg");
  setChildren(root, h("p", { class: "loading" }, "Loading preset…"));

  let preset: PresetDetail;
  let patient: Patient;
  try {
    preset = await api.getPreset(id, ctx.signal);
    patient = await api.getPatient(preset.patient_id, ctx.signal);
  } catch (e) {
    if (ctx.signal.aborted) return;
    const gone = e instanceof ApiError && e.status === 404;
    setChildren(
      root,
      h("h1", null, "Preset"),
      h("div", { class: "msg msg-error", role: "alert" }, gone ? "This preset does not exist." : `Could not load the preset. ${describeError(e)}`),
      h("p", null, h("a", { href: "/patients" }, "Back to patients")),
    );
    return;
  }
  // the controller's schema (units, labels, defaults) and the sessions that ran a version: shown without them if missing
  const [controllers, sessions] = await Promise.all([
    api.listControllers(ctx.signal).catch((): ControllerInfo[] => []),
    api.listSessions({ patient_id: patient.id, controller: preset.controller, limit: SESSIONS_LIMIT }, ctx.signal).catch(() => null),
  ]);
  if (ctx.signal.aborted) return;
  const controller = controllers.find((c) => c.name === preset.controller);
  const mayEdit = MAY_EDIT_PRESETS.has(ctx.app.user?.role ?? "");
  const reload = (text: string) => void presetPage(root, ctx, text);

  ctx.setTitle(`${preset.name} — ${patient.code}`);
  setChildren(
    root,
    h("p", { class: "crumbs" }, h("a", { href: "/patients" }, "Patients"), " / ",
      h("a", { href: `/patients/${patient.id}`, testid: "preset-patient-link" }, patient.code), " / Presets / ", preset.name),
    h(
      "div",
      { class: "page-head" },
      h("h1", null, `${preset.name} `, badge(preset.archived ? "archived" : "active", preset.archived ? "archived" : "active", "preset-status")),
      mayEdit ? archiveControl(preset, ctx, msg, reload) : null,
    ),
    msg.el,
    h(
      "section",
      { class: "card", "aria-labelledby": "pr-details" },
      h("h2", { id: "pr-details" }, "Details"),
      facts(
        [
          ["Patient", h("a", { href: `/patients/${patient.id}` }, `${patient.code} — ${patient.full_name}`)],
          ["Controller", controller?.title ? `${controller.title} (${preset.controller})` : preset.controller],
          ["Versions", String(preset.version_count)],
          ["Created", `${formatDateTime(preset.created_at)} by ${preset.created_by}`],
        ],
        "preset-facts",
      ),
      preset.archived
        ? h("p", { class: "muted" }, "Archived: it is left out of the new-session page, and no session starts from it. Restore it to use or change it.")
        : null,
      mayEdit ? null : h("p", { class: "muted", testid: "preset-read-only" }, "Clinicians and administrators add versions and archive presets; you can read the history."),
    ),
    mayEdit && !preset.archived ? newVersionSection(preset, controller, ctx, reload) : null,
    h(
      "section",
      { class: "card", "aria-labelledby": "pr-versions" },
      h("h2", { id: "pr-versions" }, "Versions"),
      h("p", { class: "muted" }, sessionsNote(sessions)),
      presetHistory(preset.versions, controller?.params_schema, sessions ? sessionsByVersion(sessions.items, preset.id) : null),
    ),
  );
  if (notice) msg.info(notice);
}

function sessionsNote(sessions: { total: number; items: Session[] } | null): string {
  const base = "Newest first; the changes are from the version before, in the units of the parameter form.";
  if (!sessions) return `${base} The sessions that ran each version could not be loaded.`;
  if (sessions.total > sessions.items.length)
    return `${base} Sessions are listed among the patient's newest ${sessions.items.length} with this controller.`;
  return base;
}

type Reload = (notice: string) => void;

function archiveControl(preset: Preset, ctx: PageContext, msg: ReturnType<typeof messageBox>, reload: Reload): HTMLElement {
  const archive = !preset.archived;
  return confirmButton({
    label: archive ? "Archive…" : "Restore",
    question: archive
      ? "Archive this preset? It leaves the new-session page and no session starts from it; its versions and the sessions that ran them stay, and it can be restored."
      : "Restore this preset? It is offered again on the new-session page.",
    confirmLabel: archive ? "Archive" : "Restore",
    testid: "preset-archive",
    danger: archive,
    act: async () => {
      try {
        await ctx.app.api.setPresetArchived(preset.id, archive);
        reload(archive ? "Archived: the new-session page no longer offers it." : "Restored: the new-session page offers it again.");
      } catch (e) {
        if (!ctx.signal.aborted) msg.error(`${archive ? "Not archived" : "Not restored"}. ${describeError(e)}`);
      }
    },
  });
}

function newVersionSection(preset: Preset, controller: ControllerInfo | undefined, ctx: PageContext, reload: Reload): HTMLElement {
  const form = newVersionForm(preset, controller, ctx, (v) => reload(`Saved as version ${v.version}; new sessions from this preset run it.`));
  return h(
    "details",
    { class: "card preset-new-version", testid: "preset-new-version" },
    h("summary", null, `New version (from version ${preset.latest.version})…`),
    h("p", { class: "muted" }, "The form shows the newest version's parameters. A version is the preset's complete parameters from now on; new sessions from the preset run it."),
    form,
  );
}

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import { facts, pager, SESSION_HEADERS, sessionRows, table } from "../ui";
import { fmt, formatDateTime } from "../units";
import { calibrationSection } from "./calibration";
import { presetsSection } from "./presets";
import { progressSection } from "./progress";

const LIMIT = 20;

export async function patientPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  const id = Number(ctx.params.id);
  ctx.setTitle(`Patient ${id}`);
  const msg = messageBox();
  setChildren(root, h("p", { class: "loading" }, "Loading patient…"), msg.el);

  let patient;
  try {
    patient = await ctx.app.api.getPatient(id, ctx.signal);
  } catch (e) {
    if (ctx.signal.aborted) return;
    setChildren(
      root,
      h("h1", null, "Patient"),
      h(
        "div",
        { class: "msg msg-error", role: "alert" },
        e instanceof ApiError && e.status === 404
          ? "This patient does not exist (or was removed). Go back to the patient list."
          : `Could not load the patient. ${describeError(e)}`,
      ),
      h("p", null, h("a", { href: "/patients" }, "Back to patients")),
    );
    return;
  }
  ctx.setTitle(`${patient.code} — ${patient.full_name}`);

  const histMsg = messageBox("patient-sessions-error");
  const hist = h("div", { class: "list-area" }, h("p", { class: "loading" }, "Loading sessions…"));

  setChildren(
    root,
    h("p", { class: "crumbs" }, h("a", { href: "/patients" }, "Patients"), " / ", patient.code),
    h(
      "div",
      { class: "page-head" },
      h("h1", null, `${patient.full_name} `, h("span", { class: "muted code" }, patient.code)),
      h("a", { class: "btn btn-primary", href: `/sessions/new?patient_id=${patient.id}`, testid: "patient-start-session" }, "Start a session"),
    ),
    h(
      "section",
      { class: "card", "aria-labelledby": "pt-details" },
      h("h2", { id: "pt-details" }, "Details"),
      facts(
        [
          ["Code", patient.code],
          ["Birth year", patient.birth_year ? String(patient.birth_year) : "—"],
          ["Affected side", patient.affected_side],
          ["Height", `${fmt(patient.height_m, 2)} m`],
          ["Body mass", `${fmt(patient.mass_kg, 1)} kg`],
          ["Forearm length", `${fmt(patient.forearm_length_m, 3)} m`],
          ["Registered", formatDateTime(patient.created_at)],
        ],
        "patient-facts",
      ),
      patient.notes ? h("div", { class: "notes" }, h("h3", null, "Notes"), h("p", null, patient.notes)) : null,
    ),
    progressSection(patient, ctx),
    calibrationSection(patient, ctx),
    presetsSection(patient, ctx),
    h("section", { "aria-labelledby": "pt-sessions" }, h("h2", { id: "pt-sessions" }, "Session history"), histMsg.el, hist),
  );

  let offset = 0;
  const load = async () => {
    try {
      const page = await ctx.app.api.listSessions({ patient_id: id, offset, limit: LIMIT }, ctx.signal);
      histMsg.clear();
      setChildren(
        hist,
        table(
          "sessions-table",
          `Sessions of ${patient.code}`,
          SESSION_HEADERS,
          sessionRows(page.items, false),
          "No sessions yet for this patient. Use “Start a session” to begin therapy.",
        ),
        pager(page.total, offset, LIMIT, (o) => {
          offset = o;
          void load();
        }),
      );
    } catch (e) {
      if (ctx.signal.aborted) return;
      setChildren(hist);
      histMsg.error(`Could not load the session history. ${describeError(e)}`);
    }
  };
  await load();
}

import type { PageContext } from "../app";
import { describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import { pager, SESSION_HEADERS_WITH_PATIENT, sessionRows, table } from "../ui";

const LIMIT = 50;
const STATUSES = ["", "starting", "running", "paused", "stopped", "faulted", "interrupted"];

export async function sessionsPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  ctx.setTitle("Sessions");
  let status = ctx.query.get("status") ?? "";
  if (!STATUSES.includes(status)) status = "";
  let offset = Math.max(0, Number(ctx.query.get("offset") ?? 0) || 0);
  const patientId = Number(ctx.query.get("patient_id")) || undefined;

  const statusSel = h(
    "select",
    { id: "sessions-status", testid: "sessions-status-filter" },
    STATUSES.map((s) => h("option", { value: s }, s ? s[0].toUpperCase() + s.slice(1) : "All")),
  );
  statusSel.value = status;
  const refresh = h("button", { type: "button", class: "btn btn-small" }, "Refresh");
  const msg = messageBox("sessions-error");
  const list = h("div", { class: "list-area" }, h("p", { class: "loading" }, "Loading sessions…"));

  setChildren(
    root,
    h("div", { class: "page-head" }, h("h1", null, "Sessions"), h("a", { class: "btn btn-primary", href: "/sessions/new" }, "New session")),
    h(
      "div",
      { class: "toolbar" },
      h("label", { for: "sessions-status" }, "Status"),
      statusSel,
      refresh,
      patientId ? h("span", { class: "muted" }, `Patient #${patientId} only — `, h("a", { href: "/sessions" }, "show all")) : null,
    ),
    msg.el,
    list,
  );

  const syncUrl = () => {
    const p = new URLSearchParams();
    if (status) p.set("status", status);
    if (patientId) p.set("patient_id", String(patientId));
    if (offset) p.set("offset", String(offset));
    ctx.app.router.updateQuery(p);
  };

  let seq = 0;
  const load = async () => {
    const mine = ++seq;
    try {
      const page = await ctx.app.api.listSessions(
        { status: status || undefined, patient_id: patientId, offset, limit: LIMIT },
        ctx.signal,
      );
      if (mine !== seq) return;
      msg.clear();
      setChildren(
        list,
        table(
          "sessions-table",
          "Therapy sessions",
          SESSION_HEADERS_WITH_PATIENT,
          sessionRows(page.items, true),
          status ? `No ${status} sessions.` : "No sessions yet. Start one from “New session”.",
        ),
        pager(page.total, offset, LIMIT, (o) => {
          offset = o;
          syncUrl();
          void load();
        }),
      );
    } catch (e) {
      if (mine !== seq || ctx.signal.aborted) return;
      msg.error(`Could not load the sessions. ${describeError(e)}`);
    }
  };

  statusSel.addEventListener("change", () => {
    status = statusSel.value;
    offset = 0;
    syncUrl();
    void load();
  });
  refresh.addEventListener("click", () => void load());
  await load();
}

import type { PageContext } from "../app";
import {
  AUDITED_ENTITIES,
  auditApiQuery,
  auditFiltersFromQuery,
  auditFiltersToQuery,
  diffRows,
  diffSummary,
  EMPTY_AUDIT_FILTERS,
  entityHref,
  type AuditFilters,
} from "../admin";
import { describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import type { AuditEntry } from "../types";
import { field, pager, table } from "../ui";
import { formatDateTime } from "../units";

const LIMIT = 50;
const ACTION_PREFIXES = ["user.", "device.", "patient.", "preset.", "session.", "calibration."];

export async function adminAuditPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  ctx.setTitle("Audit log");
  const api = ctx.app.api;
  let filters: AuditFilters = auditFiltersFromQuery(ctx.query);
  /** user id → username, for the "Who" column and the user filter. */
  const names = new Map<number, string>();

  const input = (id: string, type: string, testid: string, extra: Record<string, string> = {}) =>
    h("input", { id, type, autocomplete: "off", testid, ...extra });
  const action = field("Action", input("audit-action", "text", "audit-filter-action", { list: "audit-action-prefixes", placeholder: "e.g. user." }), {
    hint: "One action (session.start) or, ending in “.”, all of an entity's (user.).",
  });
  const user = field("User", h("select", { id: "audit-user", testid: "audit-filter-user" }, h("option", { value: "" }, "Anyone")));
  const entity = field(
    "Entity",
    h("select", { id: "audit-entity", testid: "audit-filter-entity" }, h("option", { value: "" }, "Any"), AUDITED_ENTITIES.map((e) => h("option", { value: e }, e))),
  );
  const entityId = field("Entity id", input("audit-entity-id", "text", "audit-filter-entity-id"), { hint: "e.g. a patient's number or a device id." });
  const from = field("From", input("audit-from", "date", "audit-filter-from"));
  const to = field("To", input("audit-to", "date", "audit-filter-to"), { hint: "Days in your local time, both included." });
  const controls = { action, user, entity, entityId, from, to };

  const show = (f: AuditFilters) => {
    for (const [k, c] of Object.entries(controls)) c.input.value = String(f[k as keyof typeof controls]);
  };
  const read = (): AuditFilters => ({
    action: action.input.value.trim(),
    user: user.input.value,
    entity: entity.input.value,
    entityId: entityId.input.value.trim(),
    from: from.input.value,
    to: to.input.value,
    offset: 0,
  });

  const msg = messageBox("audit-error");
  const listArea = h("div", { class: "list-area admin-list", "aria-busy": "true" }, h("p", { class: "loading" }, "Loading the audit log…"));
  const clearBtn = h("button", { type: "button", class: "btn", testid: "audit-clear" }, "Clear filters");
  const form = h(
    "form",
    { class: "card audit-filters", role: "search", "aria-label": "Filter the audit log", novalidate: true },
    h("div", { class: "grid-3" }, Object.values(controls).map((c) => c.wrap)),
    h("datalist", { id: "audit-action-prefixes" }, ACTION_PREFIXES.map((p) => h("option", { value: p }))),
    h("div", { class: "actions" }, h("button", { type: "submit", class: "btn btn-primary", testid: "audit-apply" }, "Apply filters"), clearBtn),
  );

  setChildren(
    root,
    h("div", { class: "page-head" }, h("h1", null, "Audit log")),
    h("p", { class: "muted" }, "Every change, newest first: who made it, when, and the values before → after. The filters stay in the address, so a view can be bookmarked."),
    form,
    msg.el,
    listArea,
  );

  const go = (f: AuditFilters) => {
    filters = f;
    ctx.app.router.updateQuery(auditFiltersToQuery(filters));
    void load();
  };
  form.addEventListener("submit", (ev) => {
    ev.preventDefault();
    go(read());
  });
  clearBtn.addEventListener("click", () => {
    show(EMPTY_AUDIT_FILTERS);
    go({ ...EMPTY_AUDIT_FILTERS });
  });

  const who = (e: AuditEntry): Node | string =>
    e.user_id === null ? h("span", { class: "muted" }, "system") : names.get(e.user_id) ?? `user #${e.user_id}`;
  const what = (e: AuditEntry): Node | string => {
    const href = entityHref(e.entity, e.entity_id);
    const label = `${e.entity} ${e.entity_id}`;
    return href ? h("a", { href }, label) : label;
  };

  let seq = 0;
  const load = async () => {
    const mine = ++seq;
    listArea.setAttribute("aria-busy", "true");
    try {
      const page = await api.listAudit(auditApiQuery(filters, LIMIT), ctx.signal);
      if (mine !== seq) return;
      msg.clear();
      setChildren(
        listArea,
        table(
          "audit-table",
          "Audit log",
          ["When", "Who", "Action", "Entity", "Before → after", "Client"],
          page.items.map((e) => [formatDateTime(e.at), who(e), h("span", { class: "code" }, e.action), what(e), change(e), e.client_address ?? "—"]),
          "No audit entries match these filters.",
        ),
        pager(page.total, filters.offset, LIMIT, (o) => go({ ...filters, offset: o })),
      );
    } catch (e) {
      if (mine !== seq || ctx.signal.aborted) return;
      msg.error(`Could not load the audit log. ${describeError(e)}`);
    } finally {
      if (mine === seq) listArea.setAttribute("aria-busy", "false");
    }
  };

  show(filters);
  // The user filter needs the accounts first (and the table their names), so a bookmarked ?user= shows selected.
  try {
    const users = await api.listUsers({ limit: 500 }, ctx.signal);
    for (const u of users.items) {
      names.set(u.id, u.username);
      user.input.append(h("option", { value: String(u.id), title: u.full_name || null }, u.username));
    }
  } catch (e) {
    if (ctx.signal.aborted) return;
    msg.error(`Could not load the list of users; the log is shown by user number. ${describeError(e)}`);
  }
  user.input.value = filters.user;
  await load();
}

/** The compact "field: before → after" line, opening onto every field in full. */
function change(e: AuditEntry): Node | string {
  const rows = diffRows(e.before, e.after);
  if (!rows.length) return "—";
  return h(
    "details",
    { class: "audit-change" },
    h("summary", null, diffSummary(e)),
    h(
      "dl",
      { class: "audit-diff" },
      rows.map((r) =>
        h(
          "div",
          null,
          h("dt", null, r.key),
          h("dd", null, r.before === null ? null : h("span", { class: "before" }, r.before), r.before !== null && r.after !== null ? " → " : null, r.after === null ? "(removed)" : h("span", { class: "after" }, r.after)),
        ),
      ),
    ),
  );
}

import type { PageContext } from "../app";
import { isLocked, ROLES } from "../admin";
import { ApiError, describeError } from "../api";
import { badge, h, messageBox, setChildren } from "../dom";
import type { Role, UserAccount } from "../types";
import { confirmAsk, field, formCard, pager, showSaveError, table, type Field } from "../ui";
import { formatDateTime } from "../units";

const LIMIT = 100;
/** The backend's refusal, said before anyone tries (PATCH answers 409 with the same words). */
const SELF_RULE = "You cannot disable your own account or remove your own admin role";
/** A 409 here is a rule, not stale state: the server's message is the whole story. */
const NO_HINT = { 409: "" };

export async function adminUsersPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  ctx.setTitle("Users");
  const api = ctx.app.api;
  const me = ctx.app.user;
  let offset = Math.max(0, Number(ctx.query.get("offset") ?? 0) || 0);

  const msg = messageBox("users-msg");
  const listArea = h("div", { class: "list-area admin-list", "aria-busy": "true" }, h("p", { class: "loading" }, "Loading users…"));
  const panel = h("div", { id: "user-panel" });
  const newBtn = h(
    "button",
    { type: "button", class: "btn btn-primary", "aria-expanded": "false", "aria-controls": "user-panel", testid: "new-user-toggle" },
    "New user",
  );

  const closePanel = () => {
    setChildren(panel);
    newBtn.setAttribute("aria-expanded", "false");
  };
  /** Show one form or question in the panel (one at a time) and put the focus in it. */
  const openPanel = (el: HTMLElement, focus?: () => void) => {
    setChildren(panel, el);
    (focus ?? (() => (el.querySelector("input, select, button") as HTMLElement | null)?.focus()))();
  };

  newBtn.addEventListener("click", () => {
    if (newBtn.getAttribute("aria-expanded") === "true") return closePanel();
    newBtn.setAttribute("aria-expanded", "true");
    openPanel(
      createForm(ctx, closePanel, async (u) => {
        closePanel();
        await load();
        msg.info(`User ${u.username} (${u.role}) created. Give them their initial password in person.`);
      }),
    );
  });

  setChildren(root, h("div", { class: "page-head" }, h("h1", null, "Users"), newBtn), panel, msg.el, listArea);

  /** Keep the focus where it was: on the row's re-drawn control. */
  const refocus = (testid: string) => (root.querySelector(`[data-testid="${testid}"]`) as HTMLElement | null)?.focus();
  /** After a change: reload, say what happened. */
  const applied = async (text: string, focusOn: string) => {
    closePanel();
    await load();
    msg.info(text);
    refocus(focusOn);
  };
  /** Run one change; a refusal is shown above the list with the server's words. */
  const act = async (what: () => Promise<UserAccount>, done: (u: UserAccount) => string, focusOn: string) => {
    msg.clear();
    let u: UserAccount;
    try {
      u = await what();
    } catch (e) {
      closePanel();
      msg.error(describeError(e, NO_HINT));
      refocus(focusOn);
      return;
    }
    await applied(done(u), focusOn);
  };

  const rowOf = (u: UserAccount): Array<Node | string> => {
    const self = me?.id === u.id;
    const locked = isLocked(u);

    const roleSel = h(
      "select",
      { "aria-label": `Role of ${u.username}`, testid: `user-role-${u.username}`, title: self ? SELF_RULE : null },
      ROLES.map((r) => h("option", { value: r }, r)),
    );
    roleSel.value = u.role;
    const roleBtn = h("button", { type: "button", class: "btn btn-small", testid: `user-role-save-${u.username}` }, "Change");
    roleBtn.disabled = true;
    roleSel.addEventListener("change", () => (roleBtn.disabled = roleSel.value === u.role));
    roleBtn.addEventListener("click", () =>
      act(
        () => api.updateUser(u.id, { role: roleSel.value as Role }),
        (v) => `${v.username} is now ${v.role}.`,
        `user-role-${u.username}`,
      ),
    );
    if (self) roleSel.disabled = true; // only "admin" could be kept: demoting oneself is refused

    const activeBtn = h(
      "button",
      { type: "button", class: "btn btn-small", testid: `user-active-${u.username}`, title: self ? SELF_RULE : null },
      u.is_active ? "Deactivate…" : "Reactivate",
    );
    activeBtn.disabled = self && u.is_active;
    const setActive = (active: boolean) =>
      act(
        () => api.updateUser(u.id, { is_active: active }),
        (v) => (v.is_active ? `${v.username} can sign in again.` : `${v.username} is deactivated and can no longer sign in.`),
        `user-active-${u.username}`,
      );
    activeBtn.addEventListener("click", () => {
      if (!u.is_active) return void setActive(true);
      const ask = confirmAsk({
        text: `Deactivate ${u.username}? They can no longer sign in until an administrator reactivates the account.`,
        confirmLabel: "Deactivate",
        testid: "deactivate-ask",
        onConfirm: () => setActive(false),
        onCancel: () => {
          closePanel();
          activeBtn.focus();
        },
      });
      openPanel(ask.el, ask.focus);
    });

    const resetBtn = h("button", { type: "button", class: "btn btn-small", testid: `user-password-${u.username}` }, "Reset password…");
    resetBtn.addEventListener("click", () =>
      openPanel(
        passwordForm(
          u,
          async (password) => {
            const v = await api.updateUser(u.id, { password }); // a refusal stays in the form, by its field
            await applied(`The password of ${v.username} is changed. Give them the new one in person.`, `user-password-${u.username}`);
          },
          () => {
            closePanel();
            resetBtn.focus();
          },
        ),
      ),
    );

    const unlockBtn = locked
      ? h(
          "button",
          {
            type: "button",
            class: "btn btn-small btn-primary",
            testid: `user-unlock-${u.username}`,
            onclick: () => act(() => api.unlockUser(u.id), (v) => `${v.username} is unlocked and may sign in now.`, `user-password-${u.username}`),
          },
          "Unlock",
        )
      : null;

    return [
      h("span", null, h("strong", null, u.username), self ? h("span", { class: "muted" }, " (you)") : null),
      u.full_name || "—",
      h("span", { class: "inline-controls" }, roleSel, roleBtn),
      h(
        "span",
        { class: "badges", testid: `user-status-${u.username}` },
        u.is_active ? badge("active", "active") : badge("deactivated", "inactive"),
        locked ? badge(`locked until ${formatDateTime(u.locked_until)}`, "locked") : null,
      ),
      formatDateTime(u.created_at),
      h("span", { class: "inline-controls" }, unlockBtn, activeBtn, resetBtn),
    ];
  };

  let seq = 0;
  const load = async () => {
    const mine = ++seq;
    listArea.setAttribute("aria-busy", "true");
    try {
      const page = await api.listUsers({ offset, limit: LIMIT }, ctx.signal);
      if (mine !== seq) return;
      setChildren(
        listArea,
        table("users-table", "User accounts", ["Username", "Full name", "Role", "Status", "Created", "Actions"], page.items.map(rowOf), "No users."),
        pager(page.total, offset, LIMIT, (o) => {
          offset = o;
          const q = new URLSearchParams();
          if (offset) q.set("offset", String(offset));
          ctx.app.router.updateQuery(q);
          void load();
        }),
        me ? h("p", { class: "hint" }, `${SELF_RULE}: another administrator has to do that.`) : null,
      );
    } catch (e) {
      if (mine !== seq || ctx.signal.aborted) return;
      msg.error(`Could not load the users. ${describeError(e)}`);
    } finally {
      if (mine === seq) listArea.setAttribute("aria-busy", "false");
    }
  };

  await load();
}

const PASSWORD_HINT = "At least 8 characters.";

function passwordInput(testid: string): HTMLInputElement {
  return h("input", { type: "password", name: "password", autocomplete: "new-password", minlength: "8", maxlength: "256", required: true, testid });
}

function createForm(ctx: PageContext, close: () => void, created: (u: UserAccount) => Promise<void>): HTMLElement {
  const msg = messageBox("new-user-error");
  const fields: Record<string, Field<HTMLInputElement | HTMLSelectElement>> = {
    username: field("Username", h("input", { type: "text", name: "username", autocomplete: "off", required: true, testid: "new-user-username" }), {
      hint: "2–64 letters, digits, “.”, “_” or “-”; they sign in with it.",
    }),
    full_name: field("Full name", h("input", { type: "text", name: "full_name", autocomplete: "off", testid: "new-user-full-name" }), { hint: "Optional." }),
    role: field("Role", h("select", { name: "role", testid: "new-user-role" }, ROLES.map((r) => h("option", { value: r }, r)))),
    password: field("Initial password", passwordInput("new-user-password"), { hint: PASSWORD_HINT }),
  };
  fields.role.input.value = "clinician";
  const val = (k: string) => fields[k].input.value.trim();

  return formCard({
    title: "New user",
    fields,
    msg,
    submitLabel: "Create user",
    testid: "new-user",
    onCancel: close,
    onSubmit: async () => {
      const missing = (["username", "password"] as const).filter((k) => !val(k));
      if (missing.length) {
        for (const k of missing) fields[k].setError(k === "username" ? "Enter a username." : "Enter an initial password.");
        return fields[missing[0]].input.focus();
      }
      try {
        const u = await ctx.app.api.createUser({
          username: val("username"),
          full_name: val("full_name"),
          role: val("role") as Role,
          password: fields.password.input.value,
        });
        await created(u);
      } catch (e) {
        if (e instanceof ApiError && e.status === 409) {
          fields.username.setError(e.message);
          fields.username.input.focus();
        } else {
          showSaveError(e, fields, msg, NO_HINT);
        }
      }
    },
  });
}

function passwordForm(u: UserAccount, save: (password: string) => Promise<void>, cancel: () => void): HTMLElement {
  const msg = messageBox("reset-password-error");
  const pw = field(`New password for ${u.username}`, passwordInput("reset-password-input"), { hint: PASSWORD_HINT });
  const fields: Record<string, Field<HTMLInputElement>> = { password: pw };
  return formCard({
    title: `Reset the password of ${u.username}`,
    fields,
    msg,
    submitLabel: "Set password",
    testid: "reset-password",
    onCancel: cancel,
    onSubmit: async () => {
      if (!pw.input.value) {
        pw.setError("Enter the new password.");
        return pw.input.focus();
      }
      try {
        await save(pw.input.value);
      } catch (e) {
        showSaveError(e, fields, msg, NO_HINT);
      }
    },
  });
}

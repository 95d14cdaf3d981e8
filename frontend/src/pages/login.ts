import { safeNext, type PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";

export function loginPage(root: HTMLElement, ctx: PageContext): void {
  ctx.setTitle("Log in");
  const next = safeNext(ctx.query.get("next"));
  const msg = messageBox("login-error");
  if (ctx.query.get("expired")) msg.info("Your login has expired or is no longer valid. Log in again to continue.");

  const user = h("input", {
    id: "login-username",
    name: "username",
    type: "text",
    autocomplete: "username",
    required: true,
    testid: "login-username",
  });
  const pass = h("input", {
    id: "login-password",
    name: "password",
    type: "password",
    autocomplete: "current-password",
    required: true,
    testid: "login-password",
  });
  const submit = h("button", { type: "submit", class: "btn btn-primary", testid: "login-submit" }, "Log in");

  const form = h(
    "form",
    { class: "card login-card", novalidate: true, "aria-labelledby": "login-title" },
    h("h1", { id: "login-title" }, "Log in"),
    h("p", { class: "muted" }, "Rehabilitation dashboard for clinicians and therapists."),
    h("div", { class: "field" }, h("label", { for: "login-username" }, "Username"), user),
    h("div", { class: "field" }, h("label", { for: "login-password" }, "Password"), pass),
    msg.el,
    h("div", { class: "actions" }, submit),
  );

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const username = user.value.trim();
    if (!username || !pass.value) {
      msg.error("Enter your username and password.");
      (username ? pass : user).focus();
      return;
    }
    submit.disabled = true;
    submit.textContent = "Logging in…";
    msg.clear();
    try {
      await ctx.app.api.login(username, pass.value);
      ctx.app.user = null; // reloaded for the new token
      ctx.app.navigate(next, { replace: true });
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) {
        msg.error(`${e.message}. Check your username and password and try again.`);
        pass.select();
        pass.focus();
      } else {
        msg.error(describeError(e));
      }
    } finally {
      submit.disabled = false;
      submit.textContent = "Log in";
    }
  });

  setChildren(root, h("div", { class: "login-wrap" }, form));
  user.focus();
}

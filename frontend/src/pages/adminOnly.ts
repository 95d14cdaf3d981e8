import type { PageContext, PageFn } from "../app";
import { isAdmin } from "../admin";
import { h, setChildren } from "../dom";

/** The page `page`, or for anyone but an administrator a page saying who may `what` (e.g. "manage user accounts"). */
export function adminOnly(what: string, page: PageFn): PageFn {
  return (root: HTMLElement, ctx: PageContext) => {
    if (isAdmin(ctx.app.user)) return page(root, ctx);
    const u = ctx.app.user;
    ctx.setTitle("Administrators only");
    setChildren(
      root,
      h("h1", null, "Administrators only"),
      h(
        "div",
        { class: "msg msg-info", role: "status", testid: "admin-only" },
        `Only administrators can ${what}.`,
        u ? ` You are signed in as ${u.username} (${u.role}).` : "",
        " Ask an administrator if you need this done.",
      ),
      h("p", null, h("a", { href: "/patients" }, "Go to the patient list"), "."),
    );
  };
}

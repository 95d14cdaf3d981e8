// /sessions/{id}: the live view while the session runs, its review once it has ended.

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, setChildren } from "../dom";
import { LIVE_STATUSES, type ControllerInfo, type Session } from "../types";
import { renderLive } from "./sessionLive";
import { renderReview } from "./sessionReview";

export async function sessionPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  const id = Number(ctx.params.id);
  ctx.setTitle(`Session ${id}`);
  setChildren(root, h("p", { class: "loading" }, "Loading session…"));

  let session: Session;
  try {
    session = await ctx.app.api.getSession(id, ctx.signal);
  } catch (e) {
    if (ctx.signal.aborted) return;
    setChildren(
      root,
      h("h1", null, `Session #${id}`),
      h(
        "div",
        { class: "msg msg-error", role: "alert" },
        e instanceof ApiError && e.status === 404
          ? "This session does not exist. Open it from the session list."
          : `Could not load the session. ${describeError(e)}`,
      ),
      h("p", null, h("a", { href: "/sessions" }, "Back to sessions")),
    );
    return;
  }

  // Controller titles and parameter units (optional: the page works without them).
  const controllerP: Promise<ControllerInfo | null> = ctx.app.api
    .listControllers(ctx.signal)
    .then((cs) => cs.find((c) => c.name === session.controller) ?? null)
    .catch(() => null);

  if (LIVE_STATUSES.includes(session.status)) await renderLive(root, ctx, session, controllerP);
  else await renderReview(root, ctx, session, controllerP);
}

import "uplot/dist/uPlot.min.css";
import "./styles.css";

import { App, loginUrl, type PageContext, type PageFn, type RouteName } from "./app";
import { describeError } from "./api";
import { h, setChildren } from "./dom";
import type { RouteMatch } from "./router";
import { loginPage } from "./pages/login";
import { patientsPage } from "./pages/patients";
import { patientPage } from "./pages/patient";
import { presetPage } from "./pages/preset";
import { sessionsPage } from "./pages/sessions";
import { sessionNewPage } from "./pages/sessionNew";
import { sessionPage } from "./pages/session";
import { notFoundPage } from "./pages/notFound";
import { adminOnly } from "./pages/adminOnly";
import { adminUsersPage } from "./pages/adminUsers";
import { adminDevicesPage } from "./pages/adminDevices";
import { adminAuditPage } from "./pages/adminAudit";
import { isAdmin } from "./admin";

window.__rehab = window.__rehab ?? { samplesReceived: 0 };

const PAGES: Record<Exclude<RouteName, "home">, PageFn> = {
  login: loginPage,
  patients: patientsPage,
  patient: patientPage,
  preset: presetPage,
  sessions: sessionsPage,
  sessionNew: sessionNewPage,
  session: sessionPage,
  adminUsers: adminOnly("manage user accounts", adminUsersPage),
  adminDevices: adminOnly("register, edit or retire devices", adminDevicesPage),
  adminAudit: adminOnly("read the audit log", adminAuditPage),
};

const NAV: Array<{ href: string; label: string; routes: RouteName[] }> = [
  { href: "/patients", label: "Patients", routes: ["patients", "patient", "preset"] },
  { href: "/sessions", label: "Sessions", routes: ["sessions", "session"] },
  { href: "/sessions/new", label: "New session", routes: ["sessionNew"] },
];

/** Shown to administrators only (the pages themselves refuse anyone else too). */
const ADMIN_NAV: Array<{ href: string; label: string; routes: RouteName[] }> = [
  { href: "/admin/users", label: "Users", routes: ["adminUsers"] },
  { href: "/admin/devices", label: "Devices", routes: ["adminDevices"] },
  { href: "/admin/audit", label: "Audit log", routes: ["adminAudit"] },
];

const rootEl = document.getElementById("app") as HTMLElement;
const header = h("header", { class: "app-header" });
const main = h("main", { id: "main", class: "app-main", tabindex: "-1" });
const skip = h("a", { class: "skip-link", href: "#main", "data-external": "1" }, "Skip to content");
setChildren(rootEl, skip, header, main);

let cleanups: Array<() => void> = [];
let abort: AbortController | null = null;
let renderToken = 0;
let navigations = 0;

function runCleanups(): void {
  const fns = cleanups;
  cleanups = [];
  for (const fn of fns) {
    try {
      fn();
    } catch (e) {
      console.error("cleanup failed", e);
    }
  }
}

function renderHeader(route: RouteName | null): void {
  if (!app.loggedIn || route === "login") {
    setChildren(header, h("div", { class: "brand" }, "Rehab dashboard"));
    return;
  }
  const u = app.user;
  const links = (items: typeof NAV) =>
    h(
      "ul",
      null,
      items.map((n) =>
        h("li", null, h("a", { href: n.href, "aria-current": route && n.routes.includes(route) ? "page" : null }, n.label)),
      ),
    );
  const nav = h("nav", { "aria-label": "Main" }, links(NAV));
  const adminNav = isAdmin(u)
    ? h("nav", { "aria-label": "Administration", class: "admin-nav", testid: "admin-nav" }, h("span", { class: "nav-group", "aria-hidden": "true" }, "Admin"), links(ADMIN_NAV))
    : null;
  const who = h(
    "div",
    { class: "user", testid: "current-user" },
    u ? h("span", { class: "user-name" }, u.full_name || u.username) : h("span", { class: "user-name" }, "…"),
    u ? h("span", { class: `role role-${u.role}` }, u.role) : null,
    h("button", { type: "button", class: "btn btn-ghost", testid: "logout", onclick: () => app.logout() }, "Log out"),
  );
  setChildren(header, h("a", { class: "brand", href: "/patients" }, "Rehab dashboard"), nav, adminNav, who);
}

async function onRoute(match: RouteMatch<RouteName> | null, url: string): Promise<void> {
  runCleanups();
  abort?.abort();
  const ac = new AbortController();
  abort = ac;
  const token = ++renderToken;

  if (match?.name === "home") {
    app.navigate(app.loggedIn ? "/patients" : "/login", { replace: true });
    return;
  }
  if (!app.loggedIn && match?.name !== "login") {
    app.navigate(loginUrl(url), { replace: true });
    return;
  }

  const ctx: PageContext = {
    app,
    params: match?.params ?? {},
    query: match?.query ?? new URLSearchParams(),
    signal: ac.signal,
    onCleanup(fn) {
      if (ac.signal.aborted || token !== renderToken) fn();
      else cleanups.push(fn);
    },
    setTitle(title) {
      document.title = title ? `${title} · Rehab dashboard` : "Rehab dashboard";
    },
  };

  // Who is logged in (once per token), for the header and roles.
  if (app.loggedIn && !app.user && match?.name !== "login") {
    renderHeader(match?.name ?? null);
    setChildren(main, h("p", { class: "loading" }, "Loading…"));
    try {
      app.user = await app.api.me(ac.signal);
      app.scheduleRenewal(); // once per sign-in (and per page load)
    } catch (e) {
      if (token !== renderToken) return;
      if ((e as { status?: number }).status === 401) return; // redirected to /login
      setChildren(
        main,
        h(
          "div",
          { class: "msg msg-error", role: "alert" },
          `Could not load your account. ${describeError(e)}`,
        ),
        h("button", { type: "button", class: "btn", onclick: () => app.router.resolve() }, "Try again"),
      );
      return;
    }
    if (token !== renderToken) return;
  }

  renderHeader(match?.name ?? null);
  const page = h("div", { class: "page" });
  setChildren(main, page);
  const fn = match ? PAGES[match.name as Exclude<RouteName, "home">] : notFoundPage;
  // After an in-app navigation, move keyboard/screen-reader focus to the new page.
  const focusPage = navigations++ > 0;
  try {
    await fn(page, ctx);
    if (focusPage && token === renderToken && !page.contains(document.activeElement)) {
      const heading = page.querySelector("h1") as HTMLElement | null;
      if (heading) {
        heading.tabIndex = -1;
        heading.focus({ preventScroll: true });
      }
    }
  } catch (e) {
    if (ac.signal.aborted || (e instanceof Error && e.name === "AbortError")) return;
    console.error(e);
    setChildren(page, h("div", { class: "msg msg-error", role: "alert" }, describeError(e)));
  }
}

const app = new App((m, url) => void onRoute(m, url));
app.router.start();

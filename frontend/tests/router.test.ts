import { describe, expect, it, vi } from "vitest";
import { compilePattern, isInternalLinkClick, matchRoutes, normalizePath, Router } from "../src/router";
import { loginUrl, ROUTES, safeNext } from "../src/app";

describe("route matching", () => {
  it("matches the app's deep links", () => {
    expect(matchRoutes(ROUTES, "/sessions/12")).toMatchObject({ name: "session", params: { id: "12" } });
    expect(matchRoutes(ROUTES, "/sessions/new")).toMatchObject({ name: "sessionNew", params: {} });
    expect(matchRoutes(ROUTES, "/sessions")).toMatchObject({ name: "sessions" });
    expect(matchRoutes(ROUTES, "/patients/3")).toMatchObject({ name: "patient", params: { id: "3" } });
    expect(matchRoutes(ROUTES, "/patients")).toMatchObject({ name: "patients" });
    expect(matchRoutes(ROUTES, "/login")).toMatchObject({ name: "login" });
    expect(matchRoutes(ROUTES, "/")).toMatchObject({ name: "home" });
  });

  it("refuses non-numeric ids and unknown paths", () => {
    expect(matchRoutes(ROUTES, "/sessions/abc")).toBeNull();
    expect(matchRoutes(ROUTES, "/patients/3/edit")).toBeNull();
    expect(matchRoutes(ROUTES, "/nope")).toBeNull();
  });

  it("ignores trailing slashes, duplicate slashes, query and hash", () => {
    const m = matchRoutes(ROUTES, "/sessions//12/?tab=events#top");
    expect(m).toMatchObject({ name: "session", params: { id: "12" }, path: "/sessions/12" });
    expect(m!.query.get("tab")).toBe("events");
    expect(matchRoutes(ROUTES, "/patients/?q=ann")!.query.get("q")).toBe("ann");
  });

  it("decodes parameters", () => {
    const routes = [{ name: "dev", pattern: "/devices/:id" }];
    expect(matchRoutes(routes, "/devices/pvsed%201")).toMatchObject({ params: { id: "pvsed 1" } });
    expect(matchRoutes(routes, "/devices/%E0%A4%A")).toBeNull(); // malformed escape
  });

  it("compiles patterns", () => {
    expect(compilePattern("/a/:x/b/:y(\\d+)").keys).toEqual(["x", "y"]);
    expect(compilePattern("/files/*").regex.test("/files/a/b")).toBe(true);
    expect(compilePattern("/a.b").regex.test("/axb")).toBe(false);
    expect(normalizePath("sessions/")).toBe("/sessions");
    expect(normalizePath("/")).toBe("/");
  });
});

describe("Router", () => {
  function fakeEnv(start: string) {
    const loc = { pathname: start, search: "", hash: "" };
    const set = (url: string) => {
      const u = new URL(url, "http://x");
      loc.pathname = u.pathname;
      loc.search = u.search;
      loc.hash = u.hash;
    };
    const history = {
      pushState: vi.fn((_d: unknown, _u: string, url?: string | URL | null) => set(String(url))),
      replaceState: vi.fn((_d: unknown, _u: string, url?: string | URL | null) => set(String(url))),
    };
    const target = new EventTarget();
    return { loc, history, target };
  }

  it("resolves the start URL, pushes and replaces history, follows popstate", () => {
    const env = fakeEnv("/sessions/12");
    const seen: Array<string | null> = [];
    const r = new Router(ROUTES, (m) => seen.push(m ? `${m.name}:${m.params.id ?? ""}` : null), {
      history: env.history,
      location: env.loc,
      target: env.target,
    });
    r.start();
    expect(seen).toEqual(["session:12"]);
    r.navigate("/patients?q=x");
    expect(env.history.pushState).toHaveBeenCalledWith(null, "", "/patients?q=x");
    expect(r.current?.query.get("q")).toBe("x");
    r.navigate("/login", { replace: true });
    expect(env.history.replaceState).toHaveBeenCalledWith(null, "", "/login");
    env.loc.hash = "#main"; // a hash-only change is not a new page
    env.target.dispatchEvent(new Event("popstate"));
    expect(seen.length).toBe(3);
    env.loc.pathname = "/nowhere";
    env.target.dispatchEvent(new Event("popstate"));
    expect(seen).toEqual(["session:12", "patients:", "login:", null]);
    r.stop();
    env.target.dispatchEvent(new Event("popstate"));
    expect(seen.length).toBe(4);
  });

  it("updates the query without re-rendering", () => {
    const env = fakeEnv("/patients");
    const handler = vi.fn();
    const r = new Router(ROUTES, handler, { history: env.history, location: env.loc, target: env.target });
    r.start();
    r.updateQuery(new URLSearchParams({ q: "ann" }));
    expect(env.loc.search).toBe("?q=ann");
    expect(handler).toHaveBeenCalledTimes(1);
  });
});

describe("link interception", () => {
  const plain = { button: 0, metaKey: false, ctrlKey: false, shiftKey: false, altKey: false, defaultPrevented: false };
  const a = (href: string, target = "", attrs: string[] = []) => ({ href, target, hasAttribute: (n: string) => attrs.includes(n) });
  const origin = "http://clinic.local";

  it("handles plain same-origin app links", () => {
    expect(isInternalLinkClick(plain, a("http://clinic.local/sessions/3"), origin)).toBe(true);
  });
  it("leaves modified clicks, new tabs, downloads, other origins and API links to the browser", () => {
    expect(isInternalLinkClick({ ...plain, ctrlKey: true }, a("http://clinic.local/x"), origin)).toBe(false);
    expect(isInternalLinkClick({ ...plain, button: 1 }, a("http://clinic.local/x"), origin)).toBe(false);
    expect(isInternalLinkClick(plain, a("http://clinic.local/x", "_blank"), origin)).toBe(false);
    expect(isInternalLinkClick(plain, a("http://clinic.local/x", "", ["download"]), origin)).toBe(false);
    expect(isInternalLinkClick(plain, a("http://other.org/x"), origin)).toBe(false);
    expect(isInternalLinkClick(plain, a("http://clinic.local/api/v1/docs"), origin)).toBe(false);
    expect(isInternalLinkClick({ ...plain, defaultPrevented: true }, a("http://clinic.local/x"), origin)).toBe(false);
  });
});

describe("login redirects", () => {
  it("remembers where to come back to", () => {
    expect(loginUrl("/sessions/12")).toBe("/login?next=%2Fsessions%2F12");
    expect(loginUrl("/sessions/12", true)).toBe("/login?next=%2Fsessions%2F12&expired=1");
    expect(loginUrl("/")).toBe("/login");
    expect(loginUrl("/login?next=x")).toBe("/login");
  });
  it("never follows a redirect off the site", () => {
    expect(safeNext("/sessions/12")).toBe("/sessions/12");
    expect(safeNext("//evil.example/x")).toBe("/patients");
    expect(safeNext("https://evil.example")).toBe("/patients");
    expect(safeNext(null)).toBe("/patients");
    expect(safeNext("/login")).toBe("/patients");
  });
});

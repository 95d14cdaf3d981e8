// Application context shared by the pages: API client, router, current user.

import { ApiClient, ApiError, browserTokenStore, renewDelayMs } from "./api";
import { Router, type RouteMatch, type RouteParams } from "./router";
import type { User } from "./types";
import type { LatencySummary } from "./latency";

export type RouteName =
  | "login"
  | "home"
  | "patients"
  | "patient"
  | "preset"
  | "sessions"
  | "sessionNew"
  | "session"
  | "adminUsers"
  | "adminDevices"
  | "adminAudit";

export const ROUTES: ReadonlyArray<{ name: RouteName; pattern: string }> = [
  { name: "login", pattern: "/login" },
  { name: "home", pattern: "/" },
  { name: "patients", pattern: "/patients" },
  { name: "patient", pattern: "/patients/:id(\\d+)" },
  { name: "preset", pattern: "/presets/:id(\\d+)" },
  { name: "sessions", pattern: "/sessions" },
  { name: "sessionNew", pattern: "/sessions/new" },
  { name: "session", pattern: "/sessions/:id(\\d+)" },
  { name: "adminUsers", pattern: "/admin/users" },
  { name: "adminDevices", pattern: "/admin/devices" },
  { name: "adminAudit", pattern: "/admin/audit" },
];

export interface PageContext {
  app: App;
  params: RouteParams;
  query: URLSearchParams;
  /** Aborted when the user leaves the page. */
  signal: AbortSignal;
  /** Run `fn` when the page is left (immediately if it already was). */
  onCleanup(fn: () => void): void;
  /** Set the document title (the app name is appended). */
  setTitle(title: string): void;
}

export type PageFn = (root: HTMLElement, ctx: PageContext) => void | Promise<void>;

/** Counters browser tests read (e.g. that live plots receive data). */
export interface RehabDebug {
  samplesReceived: number;
  /** Live page: how many times its charts have been drawn. */
  chartDraws?: number;
  /** Live page: device sample → drawn on the chart (ms) over the last batches; refreshed every second. */
  latency?: LatencySummary & { recent: number[] };
  /** Live page: one redraw's cost, from the charts' update to the last chart drawn (ms). */
  drawMs?: LatencySummary;
}

declare global {
  interface Window {
    __rehab: RehabDebug;
  }
}

export class App {
  readonly api: ApiClient;
  readonly router: Router<RouteName>;
  user: User | null = null;
  private onRoute: (m: RouteMatch<RouteName> | null, url: string) => void;
  private renewTimer: ReturnType<typeof setTimeout> | null = null;

  constructor(onRoute: (m: RouteMatch<RouteName> | null, url: string) => void) {
    this.onRoute = onRoute;
    this.api = new ApiClient({
      tokens: browserTokenStore(),
      onUnauthorized: () => this.sessionExpired(),
    });
    this.router = new Router<RouteName>(ROUTES, (m, url) => this.onRoute(m, url));
  }

  get loggedIn(): boolean {
    return this.api.tokens.get() !== null;
  }

  navigate(url: string, opts: { replace?: boolean } = {}): void {
    this.router.navigate(url, opts);
  }

  /** Keep the short-lived token fresh while the page is open: renew it halfway to its expiry. */
  scheduleRenewal(): void {
    if (this.renewTimer !== null) clearTimeout(this.renewTimer);
    this.renewTimer = null;
    const token = this.api.tokens.get();
    const delay = token ? renewDelayMs(token, Date.now()) : null;
    if (delay === null) return;
    this.renewTimer = setTimeout(() => {
      this.api.refresh().then(
        () => this.scheduleRenewal(),
        (err: unknown) => {
          // 401 already led to the login page; otherwise (offline) try again shortly
          if (!(err instanceof ApiError && err.status === 401)) this.renewTimer = setTimeout(() => this.scheduleRenewal(), 30_000);
        },
      );
    }, delay);
  }

  /** The token is gone or rejected: back to the login page, then back here. */
  sessionExpired(): void {
    if (this.renewTimer !== null) clearTimeout(this.renewTimer);
    this.user = null;
    const here = this.router.currentUrl();
    if (here.startsWith("/login")) return;
    // Defer so the failing call's own error handling finishes first.
    queueMicrotask(() => this.navigate(loginUrl(here, true), { replace: true }));
  }

  logout(): void {
    if (this.renewTimer !== null) clearTimeout(this.renewTimer);
    void this.api.logout();
    this.user = null;
    this.navigate("/login", { replace: false });
  }
}

export function loginUrl(next: string, expired = false): string {
  const q = new URLSearchParams();
  if (next && next !== "/" && !next.startsWith("/login")) q.set("next", next);
  if (expired) q.set("expired", "1");
  const s = q.toString();
  return "/login" + (s ? `?${s}` : "");
}

/** Only same-site paths are followed after login (no open redirect). */
export function safeNext(next: string | null): string {
  if (!next || !next.startsWith("/") || next.startsWith("//") || next.startsWith("/login")) return "/patients";
  return next;
}

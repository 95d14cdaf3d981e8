// A tiny History-API router: patterns like "/sessions/:id", deep links work
// because the backend serves index.html for every unknown non-API path.

export type RouteParams = Record<string, string>;

export interface RouteDef<N extends string = string> {
  name: N;
  pattern: string;
}

export interface RouteMatch<N extends string = string> {
  name: N;
  params: RouteParams;
  path: string;
  query: URLSearchParams;
}

interface Compiled<N extends string> {
  def: RouteDef<N>;
  regex: RegExp;
  keys: string[];
}

function escapeRegex(s: string): string {
  return s.replace(/[.*+?^${}()|[\]\\]/g, "\\$&");
}

export function compilePattern(pattern: string): { regex: RegExp; keys: string[] } {
  const keys: string[] = [];
  const parts = normalizePath(pattern)
    .split("/")
    .filter(Boolean)
    .map((seg) => {
      if (seg === "*") {
        keys.push("rest");
        return "(.*)";
      }
      if (seg.startsWith(":")) {
        const numeric = seg.endsWith("(\\d+)");
        const key = numeric ? seg.slice(1, -5) : seg.slice(1);
        keys.push(key);
        return numeric ? "(\\d+)" : "([^/]+)";
      }
      return escapeRegex(seg);
    });
  const src = parts.length ? "^/" + parts.join("/") + "$" : "^/$";
  return { regex: new RegExp(src), keys };
}

/** Collapse duplicate slashes and drop a trailing slash (except for "/"). */
export function normalizePath(path: string): string {
  let p = path.replace(/\/{2,}/g, "/");
  if (!p.startsWith("/")) p = "/" + p;
  if (p.length > 1 && p.endsWith("/")) p = p.slice(0, -1);
  return p;
}

export function matchRoutes<N extends string>(
  routes: ReadonlyArray<RouteDef<N>>,
  url: string,
): RouteMatch<N> | null {
  const compiled: Compiled<N>[] = routes.map((def) => ({ def, ...compilePattern(def.pattern) }));
  return matchCompiled(compiled, url);
}

function splitUrl(url: string): { path: string; query: URLSearchParams } {
  const hashIdx = url.indexOf("#");
  const noHash = hashIdx >= 0 ? url.slice(0, hashIdx) : url;
  const qIdx = noHash.indexOf("?");
  const rawPath = qIdx >= 0 ? noHash.slice(0, qIdx) : noHash;
  const query = new URLSearchParams(qIdx >= 0 ? noHash.slice(qIdx + 1) : "");
  return { path: normalizePath(rawPath || "/"), query };
}

function matchCompiled<N extends string>(compiled: Compiled<N>[], url: string): RouteMatch<N> | null {
  const { path, query } = splitUrl(url);
  for (const c of compiled) {
    const m = c.regex.exec(path);
    if (!m) continue;
    const params: RouteParams = {};
    let ok = true;
    c.keys.forEach((k, i) => {
      try {
        params[k] = decodeURIComponent(m[i + 1]);
      } catch {
        ok = false;
      }
    });
    if (!ok) continue;
    return { name: c.def.name, params, path, query };
  }
  return null;
}

/** What the router needs from the browser; tests pass fakes. */
export interface HistoryLike {
  pushState(data: unknown, unused: string, url?: string | URL | null): void;
  replaceState(data: unknown, unused: string, url?: string | URL | null): void;
}
export interface LocationLike {
  pathname: string;
  search: string;
  hash: string;
}

export interface RouterOptions {
  history?: HistoryLike;
  location?: LocationLike;
  /** Where to listen for popstate and link clicks (window in the browser). */
  target?: EventTarget;
}

export type RouteHandler<N extends string> = (match: RouteMatch<N> | null, url: string) => void;

/** Should a click on this anchor be handled in-page? (pure; exported for tests) */
export function isInternalLinkClick(
  ev: { button: number; metaKey: boolean; ctrlKey: boolean; shiftKey: boolean; altKey: boolean; defaultPrevented: boolean },
  anchor: { href: string; target: string; hasAttribute(name: string): boolean },
  origin: string,
): boolean {
  if (ev.defaultPrevented || ev.button !== 0) return false;
  if (ev.metaKey || ev.ctrlKey || ev.shiftKey || ev.altKey) return false;
  if (anchor.target && anchor.target !== "_self") return false;
  if (anchor.hasAttribute("download") || anchor.hasAttribute("data-external")) return false;
  let u: URL;
  try {
    u = new URL(anchor.href, origin);
  } catch {
    return false;
  }
  if (u.origin !== origin) return false;
  if (u.pathname.startsWith("/api/")) return false;
  return true;
}

export class Router<N extends string = string> {
  private readonly compiled: Compiled<N>[];
  private readonly history: HistoryLike;
  private readonly location: LocationLike;
  private readonly target: EventTarget | null;
  private readonly handler: RouteHandler<N>;
  private started = false;
  current: RouteMatch<N> | null = null;

  constructor(routes: ReadonlyArray<RouteDef<N>>, handler: RouteHandler<N>, opts: RouterOptions = {}) {
    this.compiled = routes.map((def) => ({ def, ...compilePattern(def.pattern) }));
    this.handler = handler;
    this.history = opts.history ?? window.history;
    this.location = opts.location ?? window.location;
    this.target = opts.target ?? (typeof window !== "undefined" ? window : null);
  }

  match(url: string): RouteMatch<N> | null {
    return matchCompiled(this.compiled, url);
  }

  /** The current URL (path + query), as the address bar shows it. */
  currentUrl(): string {
    return this.location.pathname + this.location.search;
  }

  start(): void {
    if (this.started) return;
    this.started = true;
    this.target?.addEventListener("popstate", this.onPopState);
    this.target?.addEventListener("click", this.onClick as EventListener);
    this.resolve();
  }

  stop(): void {
    this.started = false;
    this.target?.removeEventListener("popstate", this.onPopState);
    this.target?.removeEventListener("click", this.onClick as EventListener);
  }

  navigate(url: string, opts: { replace?: boolean } = {}): void {
    if (opts.replace) this.history.replaceState(null, "", url);
    else this.history.pushState(null, "", url);
    this.resolve();
  }

  /** Change the query string in place without re-rendering the page (e.g. a search box). */
  updateQuery(query: URLSearchParams): void {
    const s = query.toString();
    this.history.replaceState(null, "", this.location.pathname + (s ? `?${s}` : ""));
  }

  private lastUrl: string | null = null;

  resolve(): void {
    const url = this.currentUrl();
    this.lastUrl = url;
    this.current = this.match(url);
    this.handler(this.current, url);
  }

  private onPopState = (): void => {
    // A change of the hash alone (e.g. the skip link) is not a new page.
    if (this.currentUrl() === this.lastUrl) return;
    this.resolve();
  };

  private onClick = (ev: MouseEvent): void => {
    const el = ev.target as Element | null;
    const a = el && typeof el.closest === "function" ? (el.closest("a[href]") as HTMLAnchorElement | null) : null;
    if (!a) return;
    if (!isInternalLinkClick(ev, a, window.location.origin)) return;
    const u = new URL(a.href, window.location.origin);
    ev.preventDefault();
    this.navigate(u.pathname + u.search + u.hash);
  };
}

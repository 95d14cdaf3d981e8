// A tiny element builder so pages stay readable without a framework.

type Child = Node | string | number | null | undefined | false;
type Attrs = Record<string, string | number | boolean | null | undefined | EventListener>;

export function h<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Attrs | null = null,
  ...children: Array<Child | Child[]>
): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  if (attrs) {
    for (const [k, v] of Object.entries(attrs)) {
      if (v === null || v === undefined || v === false) continue;
      if (k.startsWith("on") && typeof v === "function") {
        el.addEventListener(k.slice(2).toLowerCase(), v as EventListener);
      } else if (k === "class") {
        el.className = String(v);
      } else if (k === "testid") {
        el.setAttribute("data-testid", String(v));
      } else if (v === true) {
        el.setAttribute(k, "");
      } else if (k === "value" && "value" in el) {
        (el as HTMLInputElement).value = String(v);
      } else {
        el.setAttribute(k, String(v));
      }
    }
  }
  append(el, children);
  return el;
}

export function append(el: Element, children: Array<Child | Child[]>): void {
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
}

export function clear(el: Element): void {
  while (el.firstChild) el.removeChild(el.firstChild);
}

/** Replace an element's children. */
export function setChildren(el: Element, ...children: Array<Child | Child[]>): void {
  clear(el);
  append(el, children);
}

/** A message area tied to an action: role=alert for errors, status for progress. */
export function messageBox(testid?: string): {
  el: HTMLDivElement;
  error(text: string): void;
  info(text: string): void;
  clear(): void;
} {
  const el = h("div", { class: "msg", "aria-live": "polite", testid: testid ?? null });
  el.hidden = true;
  return {
    el,
    error(text) {
      el.hidden = false;
      el.className = "msg msg-error";
      el.setAttribute("role", "alert");
      el.textContent = text;
    },
    info(text) {
      el.hidden = false;
      el.className = "msg msg-info";
      el.setAttribute("role", "status");
      el.textContent = text;
    },
    clear() {
      el.hidden = true;
      el.textContent = "";
      el.removeAttribute("role");
    },
  };
}

let idCounter = 0;
export function uid(prefix = "f"): string {
  idCounter += 1;
  return `${prefix}-${idCounter}`;
}

export function link(href: string, text: string, attrs: Attrs = {}): HTMLAnchorElement {
  return h("a", { href, ...attrs }, text);
}

/** A status pill (running / stopped / faulted / online …). */
export function badge(text: string, kind: string, testid?: string): HTMLSpanElement {
  return h("span", { class: `badge badge-${kind.replace(/[^a-z0-9_-]/gi, "")}`, testid: testid ?? null, "data-status": kind }, text);
}

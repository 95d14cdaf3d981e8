// The 3D view in the session page: viser's page, served and proxied by the backend (backend/viewer), in an
// iframe. A computer without graphics acceleration draws it in software and it then takes most of the CPU the
// live charts need, so the live view can be paused; the choice is kept in this browser.

import { describeError } from "./api";
import { h, setChildren } from "./dom";

const PAUSED_KEY = "rehab.view3d.paused";

type Prefs = Pick<Storage, "getItem" | "setItem" | "removeItem">;

function defaultPrefs(): Prefs | null {
  try {
    return window.localStorage;
  } catch {
    return null; // storage refused (private mode): the view simply starts shown
  }
}

export function view3dPaused(prefs: Prefs | null = defaultPrefs()): boolean {
  return prefs?.getItem(PAUSED_KEY) === "1";
}

export function setView3dPaused(paused: boolean, prefs: Prefs | null = defaultPrefs()): void {
  if (paused) prefs?.setItem(PAUSED_KEY, "1");
  else prefs?.removeItem(PAUSED_KEY);
}

/** The iframe of a viewer page at `url`. */
export function viewerIframe(url: string, title: string): HTMLIFrameElement {
  return h("iframe", { src: url, title, testid: "viewer-frame", class: "viewer-frame", loading: "eager", referrerpolicy: "same-origin" });
}

export function viewerUnavailable(box: HTMLElement, err: unknown): void {
  setChildren(box, h("div", { class: "msg msg-error", role: "alert" }, `The 3D view is not available. ${describeError(err)}`));
}

/**
 * The live 3D view with a Pause / Show button: `box` holds the iframe (or, paused, a note saying why one would
 * pause it); `load` asks the backend for the viewer's address each time the view is shown.
 */
export function pausableViewer(opts: {
  title: string;
  load: () => Promise<{ url: string }>;
  isGone: () => boolean;
}): { box: HTMLElement; toggle: HTMLButtonElement } {
  const box = h("div", { class: "viewer" });
  const toggle = h("button", { type: "button", class: "btn btn-small", testid: "viewer-toggle", "aria-pressed": "false" });
  let paused = view3dPaused();
  let generation = 0; // a late answer for a view that has since been paused is dropped

  const render = (): void => {
    const mine = ++generation;
    toggle.textContent = paused ? "Show 3D view" : "Pause 3D view";
    toggle.setAttribute("aria-pressed", String(paused));
    if (paused) {
      setChildren(box, h("p", { class: "muted viewer-paused", testid: "viewer-paused" },
        "The 3D view is paused, so the charts get the computer's full attention (on a computer without graphics acceleration the view takes most of its CPU). The session goes on unchanged."));
      return;
    }
    setChildren(box, h("p", { class: "muted" }, "Loading the 3D view…"));
    opts
      .load()
      .then((v) => {
        if (mine === generation && !opts.isGone()) setChildren(box, viewerIframe(v.url, opts.title));
      })
      .catch((e) => {
        if (mine === generation && !opts.isGone()) viewerUnavailable(box, e);
      });
  };
  toggle.addEventListener("click", () => {
    paused = !paused;
    setView3dPaused(paused);
    render();
  });
  render();
  return { box, toggle };
}

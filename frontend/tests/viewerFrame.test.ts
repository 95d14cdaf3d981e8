import { describe, expect, it } from "vitest";
import { setView3dPaused, view3dPaused } from "../src/viewerFrame";

function memoryStorage() {
  const items = new Map<string, string>();
  return {
    getItem: (k: string) => items.get(k) ?? null,
    setItem: (k: string, v: string) => void items.set(k, v),
    removeItem: (k: string) => void items.delete(k),
    size: () => items.size,
  };
}

describe("the 3D view's pause, kept in the browser", () => {
  it("starts shown, stays paused once paused, and leaves nothing behind when shown again", () => {
    const prefs = memoryStorage();
    expect(view3dPaused(prefs)).toBe(false);
    setView3dPaused(true, prefs);
    expect(view3dPaused(prefs)).toBe(true);
    setView3dPaused(false, prefs);
    expect(view3dPaused(prefs)).toBe(false);
    expect(prefs.size()).toBe(0);
  });

  it("without storage (refused by the browser) the view is shown", () => {
    expect(view3dPaused(null)).toBe(false);
    expect(() => setView3dPaused(true, null)).not.toThrow();
  });
});

// The 3D replay of an ended session: the time slider's logic (no DOM). The backend's viewer draws the
// recorded state at a time (PUT /sessions/{id}/viewer/replay); the page only says which time, one request
// in flight at a time, the newest position winning.

import { RAD_TO_DEG } from "./units";
import type { ReadoutDef, SessionLayout } from "./layouts";

/** The slider's keyboard steps (s): arrow keys, Page Up / Page Down. */
export const KEY_STEP_S = 0.1;
export const PAGE_STEP_S = 5;
/** How often the page moves the slider while playing (ms). */
export const PLAY_TICK_MS = 50;
export const SPEEDS = [0.5, 1, 2, 4] as const;

/** "12.3 s of 60.0 s" (the slider's aria-valuetext and the time shown next to it). */
export function formatReplayTime(t: number, duration: number): string {
  const f = (v: number) => `${(Number.isFinite(v) ? Math.max(0, v) : 0).toFixed(1)} s`;
  return `${f(t)} of ${f(duration)}`;
}

/** `t` inside the recording, [0, duration]. */
export function clampTime(t: number, duration: number): number {
  if (!Number.isFinite(t)) return 0;
  return Math.min(Math.max(t, 0), Math.max(duration, 0));
}

/**
 * The slider's time after a key, or null for a key it leaves alone. The slider takes any value (step="any",
 * so that End reaches the very last sample); its keys are these.
 */
export function keyTime(key: string, t: number, duration: number): number | null {
  const steps: Record<string, number> = {
    ArrowRight: KEY_STEP_S,
    ArrowUp: KEY_STEP_S,
    ArrowLeft: -KEY_STEP_S,
    ArrowDown: -KEY_STEP_S,
    PageUp: PAGE_STEP_S,
    PageDown: -PAGE_STEP_S,
  };
  if (key === "Home") return 0;
  if (key === "End") return Math.max(duration, 0);
  if (!(key in steps)) return null;
  // to the next whole step (0.1, 0.2 … or 5, 10 …), not a drifting sum of steps
  const step = Math.abs(steps[key]);
  const n = steps[key] > 0 ? Math.floor(t / step + 1e-9) + 1 : Math.ceil(t / step - 1e-9) - 1;
  return clampTime(+(n * step).toFixed(6), duration);
}

const JOINT_NAMES: Record<number, string[]> = { 1: ["elbow"], 2: ["shoulder", "elbow"] };

/**
 * What the replay reads out at the slider's time: the joint angles (actual and reference, degrees), then the
 * layout's own readouts that are not angles. Test ids are the live page's with a `replay-` prefix.
 */
export function replayReadouts(layout: SessionLayout, columns: readonly string[]): ReadoutDef[] {
  const joints = columns.filter((c) => /^q_\d+$/.test(c)).sort();
  const names = JOINT_NAMES[joints.length] ?? joints;
  const angles: ReadoutDef[] = [];
  joints.forEach((col, i) => {
    const name = names[i] ?? col;
    angles.push({ label: `${name} θ`, testid: `replay-${col}`, value: { col, k: RAD_TO_DEG }, unit: "°", decimals: 1 });
    const ref = col.replace("q_", "q_ref_");
    if (columns.includes(ref))
      angles.push({ label: `${name} θ ref`, testid: `replay-${ref}`, value: { col: ref, k: RAD_TO_DEG }, unit: "°", decimals: 1 });
  });
  const others = layout.readouts
    .filter((r) => !("col" in r.value && /^q(_ref)?_\d+$/.test(r.value.col)))
    .map((r) => ({ ...r, testid: r.testid.replace(/^readout-/, "replay-") }));
  return [...angles, ...others];
}

/**
 * Sends slider positions to the viewer one at a time: while one request is out, only the newest position
 * waits. A refused request may be retried after a delay (`onError` returns it in ms, or null to drop it).
 */
export class ReplaySeeker<R> {
  private busy = false;
  private pending: number | null = null;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private disposed = false;

  constructor(
    private readonly send: (t: number) => Promise<R>,
    private readonly onShown: (result: R, t: number) => void,
    private readonly onError: (error: unknown, t: number) => number | null,
  ) {}

  seek(t: number): void {
    if (this.disposed) return;
    if (this.busy || this.timer !== null) {
      this.pending = t;
      return;
    }
    this.busy = true;
    this.send(t).then(
      (result) => {
        this.busy = false;
        if (!this.disposed) this.onShown(result, t);
        this.next();
      },
      (error: unknown) => {
        this.busy = false;
        if (this.disposed) return;
        const retry = this.onError(error, t);
        if (retry !== null) {
          this.pending ??= t;
          this.timer = setTimeout(() => {
            this.timer = null;
            this.next();
          }, retry);
        } else {
          this.next();
        }
      },
    );
  }

  /** A request is out or waiting. */
  get active(): boolean {
    return this.busy || this.pending !== null || this.timer !== null;
  }

  private next(): void {
    if (this.pending === null || this.disposed) return;
    const t = this.pending;
    this.pending = null;
    this.seek(t);
  }

  dispose(): void {
    this.disposed = true;
    if (this.timer !== null) clearTimeout(this.timer);
    this.timer = null;
    this.pending = null;
  }
}

/** Play / pause over a recording of `duration` s at a speed, on a clock in ms (performance.now by default). */
export class ReplayClock {
  private startedAt = 0;
  private from = 0;
  playing = false;
  speed = 1;

  constructor(
    public duration: number,
    private readonly now: () => number = () => performance.now(),
  ) {}

  /** Start from `t` (back to the start when `t` is at the end). */
  play(t: number): void {
    this.from = t >= this.duration ? 0 : clampTime(t, this.duration);
    this.startedAt = this.now();
    this.playing = true;
  }

  pause(): void {
    this.playing = false;
  }

  setSpeed(speed: number, t: number): void {
    this.speed = speed;
    if (this.playing) this.play(t);
  }

  /** The time now; playing stops at the end. */
  position(): number {
    const t = clampTime(this.from + ((this.now() - this.startedAt) / 1000) * this.speed, this.duration);
    if (t >= this.duration) this.playing = false;
    return t;
  }
}

// Unit conversion and formatting. Data are SI (radians); the interface shows degrees.

export const RAD_TO_DEG = 180 / Math.PI;
export const DEG_TO_RAD = Math.PI / 180;

export function radToDeg(rad: number): number {
  return rad * RAD_TO_DEG;
}

export function degToRad(deg: number): number {
  return deg * DEG_TO_RAD;
}

/** Convert an array of radians to degrees; non-finite values become null (a gap in the plot). */
export function arrayRadToDeg(values: ArrayLike<number | null | undefined>): (number | null)[] {
  const out = new Array<number | null>(values.length);
  for (let i = 0; i < values.length; i++) {
    const v = values[i];
    out[i] = typeof v === "number" && Number.isFinite(v) ? v * RAD_TO_DEG : null;
  }
  return out;
}

/** Format a number with a fixed number of decimals, or an em dash when missing. */
export function fmt(value: number | null | undefined, decimals = 1): string {
  if (value === null || value === undefined || !Number.isFinite(value)) return "—";
  return value.toFixed(decimals);
}

/**
 * Parse an API timestamp. The backend's ISO strings may come without a zone
 * (naive UTC from SQLite); those are read as UTC.
 */
export function parseTimestamp(s: string | null | undefined): Date | null {
  if (!s) return null;
  const hasZone = /([zZ]|[+-]\d\d:?\d\d)$/.test(s);
  const d = new Date(hasZone ? s : s + "Z");
  return Number.isNaN(d.getTime()) ? null : d;
}

export function formatDateTime(s: string | null | undefined): string {
  const d = parseTimestamp(s);
  if (!d) return "—";
  return d.toLocaleString(undefined, {
    year: "numeric",
    month: "short",
    day: "2-digit",
    hour: "2-digit",
    minute: "2-digit",
    second: "2-digit",
  });
}

/** Time into a session: "12.3 s", "2:05.3" from one minute, "1:02:05" from one hour. */
export function formatSessionTime(seconds: number | null | undefined): string {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return "—";
  const neg = seconds < 0;
  const s = Math.abs(seconds);
  const pad = (n: number, w = 2) => String(n).padStart(w, "0");
  let out: string;
  if (s < 60) out = `${s.toFixed(1)} s`;
  else if (s < 3600) {
    const m = Math.floor(s / 60);
    out = `${m}:${(s - m * 60).toFixed(1).padStart(4, "0")}`;
  } else {
    const h = Math.floor(s / 3600);
    const m = Math.floor((s % 3600) / 60);
    out = `${h}:${pad(m)}:${pad(Math.floor(s % 60))}`;
  }
  return neg ? `−${out}` : out;
}

/** "1 h 02 min", "3 min 05 s", "12 s". */
export function formatDuration(seconds: number | null | undefined): string {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds) || seconds < 0) return "—";
  const s = Math.floor(seconds);
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  const sec = s % 60;
  const pad = (n: number) => String(n).padStart(2, "0");
  if (h > 0) return `${h} h ${pad(m)} min`;
  if (m > 0) return `${m} min ${pad(sec)} s`;
  return `${sec} s`;
}

/** Duration of a session in seconds: until stopped_at, or until `now` while it runs. */
export function sessionDurationSeconds(
  startedAt: string | null | undefined,
  stoppedAt: string | null | undefined,
  now: Date = new Date(),
): number | null {
  const start = parseTimestamp(startedAt);
  if (!start) return null;
  const end = parseTimestamp(stoppedAt) ?? now;
  return Math.max(0, (end.getTime() - start.getTime()) / 1000);
}

// A preset's versions, newest first: who saved each and when, its note, the parameters it changed from the
// version before (old → new) and the sessions that ran it.

import { h } from "../dom";
import { diffParams, historyOf } from "../presetVersions";
import type { ParamsSchema, PresetVersion, Session } from "../types";
import { statusBadge, table } from "../ui";
import { formatDateTime } from "../units";

/** The list of versions; `sessions`: version number → the sessions that ran it (null: not known). */
export function presetHistory(
  versions: readonly PresetVersion[],
  schema: ParamsSchema | null | undefined,
  sessions: Map<number, Session[]> | null,
): HTMLElement {
  const history = historyOf(versions);
  return h(
    "div",
    { class: "preset-history", testid: "preset-versions" },
    history.map(({ version, previous }, i) => versionItem(version, previous, schema, sessions, i === 0)),
  );
}

function versionItem(
  v: PresetVersion,
  prev: PresetVersion | null,
  schema: ParamsSchema | null | undefined,
  sessions: Map<number, Session[]> | null,
  latest: boolean,
): HTMLElement {
  const changes = diffParams(prev?.params ?? null, v.params, schema);
  const against = prev ? `version ${prev.version}` : "the controller's defaults";
  const ran = sessions?.get(v.version) ?? [];
  return h(
    "article",
    { class: "preset-version", testid: `preset-version-${v.version}`, "aria-labelledby": `pv-${v.id}` },
    h("h3", { id: `pv-${v.id}` }, `Version ${v.version}`, latest ? h("span", { class: "muted" }, " · newest, used by new sessions") : null),
    h("p", { class: "muted" }, `Saved ${formatDateTime(v.created_at)} by ${v.created_by}`),
    v.note ? h("p", { class: "version-note", testid: "preset-version-note" }, v.note) : null,
    changes.length
      ? table(
          "preset-version-changes",
          `Parameters version ${v.version} changed from ${against}`,
          ["Parameter", `Changed from ${against}`],
          changes.map((c) => [
            h("span", null, c.label, c.label !== c.name ? h("span", { class: "param-name" }, ` ${c.name}`) : null),
            h("span", null, h("span", { class: "change-old" }, c.before), h("span", { class: "change-arrow" }, " → "),
              h("span", { class: "change-new" }, c.after)),
          ]),
        )
      : h("p", { class: "muted" }, prev ? `The same parameters as version ${prev.version}.` : "The controller's defaults throughout."),
    sessions === null
      ? null
      : h(
          "p",
          { class: "version-sessions", testid: "preset-version-sessions" },
          ran.length
            ? [`Ran in ${ran.length === 1 ? "session" : `${ran.length} sessions`}: `,
               ...ran.flatMap((s, k) => [k ? ", " : "", h("a", { href: `/sessions/${s.id}` }, `#${s.id}`), " ", statusBadge(s.status)])]
            : "No session has run this version yet.",
        ),
  );
}

import type { PageContext } from "../app";
import { ApiError, describeError } from "../api";
import { h, messageBox, setChildren } from "../dom";
import type { AffectedSide, Patient, PatientCreate } from "../types";
import { debounce, field, pager, table, type Field } from "../ui";
import { formatDateTime } from "../units";

const LIMIT = 50;

export async function patientsPage(root: HTMLElement, ctx: PageContext): Promise<void> {
  ctx.setTitle("Patients");
  let q = ctx.query.get("q") ?? "";
  let offset = Math.max(0, Number(ctx.query.get("offset") ?? 0) || 0);

  const search = h("input", {
    type: "search",
    id: "patient-search",
    value: q,
    placeholder: "Code or name",
    autocomplete: "off",
    testid: "patients-search",
  });
  const listMsg = messageBox("patients-error");
  const listArea = h("div", { class: "list-area", "aria-busy": "true" });
  const newBtn = h(
    "button",
    { type: "button", class: "btn btn-primary", "aria-expanded": "false", "aria-controls": "new-patient", testid: "new-patient-toggle" },
    "New patient",
  );
  const formArea = h("div", { id: "new-patient" });
  formArea.hidden = true;

  newBtn.addEventListener("click", () => {
    const open = formArea.hidden;
    formArea.hidden = !open;
    newBtn.setAttribute("aria-expanded", String(open));
    if (open) {
      if (!formArea.firstChild) formArea.append(createForm(ctx, () => (formArea.hidden = true)));
      (formArea.querySelector("input") as HTMLInputElement | null)?.focus();
    }
  });

  setChildren(
    root,
    h("div", { class: "page-head" }, h("h1", null, "Patients"), newBtn),
    formArea,
    h(
      "div",
      { class: "toolbar", role: "search" },
      h("label", { for: "patient-search" }, "Search"),
      search,
    ),
    listMsg.el,
    listArea,
  );

  let seq = 0;
  const load = async () => {
    const mine = ++seq;
    listArea.setAttribute("aria-busy", "true");
    try {
      const page = await ctx.app.api.listPatients({ q: q || undefined, offset, limit: LIMIT }, ctx.signal);
      if (mine !== seq) return;
      listMsg.clear();
      setChildren(
        listArea,
        table(
          "patients-table",
          "Patients",
          ["Code", "Name", "Birth year", "Affected side", "Registered", ""],
          page.items.map((p: Patient) => [
            h("a", { href: `/patients/${p.id}` }, p.code),
            p.full_name,
            p.birth_year ? String(p.birth_year) : "—",
            p.affected_side,
            formatDateTime(p.created_at),
            h("a", { href: `/sessions/new?patient_id=${p.id}`, "aria-label": `Start session for ${p.code}` }, "Start session"),
          ]),
          q ? `No patient matches “${q}”. Try another search or create the patient.` : "No patients yet. Create the first one with “New patient”.",
        ),
        pager(page.total, offset, LIMIT, (o) => {
          offset = o;
          syncUrl();
          void load();
        }),
      );
    } catch (e) {
      if (mine !== seq || ctx.signal.aborted) return;
      listMsg.error(`Could not load the patients. ${describeError(e)}`);
    } finally {
      if (mine === seq) listArea.setAttribute("aria-busy", "false");
    }
  };

  const syncUrl = () => {
    const p = new URLSearchParams();
    if (q) p.set("q", q);
    if (offset) p.set("offset", String(offset));
    ctx.app.router.updateQuery(p);
  };

  const onSearch = debounce(() => {
    q = search.value.trim();
    offset = 0;
    syncUrl();
    void load();
  }, 250);
  search.addEventListener("input", onSearch);
  ctx.onCleanup(onSearch.cancel);

  await load();
}

interface NumSpec {
  name: keyof PatientCreate;
  label: string;
  unit: string;
  required: boolean;
  integer?: boolean;
  min: number;
  max: number;
  step: string;
  placeholder: string;
}

const NUMS: NumSpec[] = [
  { name: "birth_year", label: "Birth year", unit: "", required: false, integer: true, min: 1900, max: new Date().getFullYear(), step: "1", placeholder: "e.g. 1958" },
  { name: "height_m", label: "Height", unit: "m", required: true, min: 0.3, max: 2.6, step: "0.01", placeholder: "e.g. 1.72" },
  { name: "mass_kg", label: "Body mass", unit: "kg", required: true, min: 5, max: 400, step: "0.1", placeholder: "e.g. 70" },
  { name: "forearm_length_m", label: "Forearm length", unit: "m", required: true, min: 0.05, max: 0.8, step: "0.005", placeholder: "e.g. 0.27" },
];

function createForm(ctx: PageContext, close: () => void): HTMLElement {
  const msg = messageBox("new-patient-error");
  const fields: Record<string, Field<HTMLInputElement | HTMLSelectElement | HTMLTextAreaElement>> = {};

  fields.code = field("Patient code", h("input", { type: "text", name: "code", required: true, autocomplete: "off", testid: "patient-code" }), {
    hint: "The clinic's pseudonymous identifier, e.g. P-0042.",
  });
  fields.full_name = field("Full name", h("input", { type: "text", name: "full_name", required: true, autocomplete: "off", testid: "patient-full-name" }));
  for (const n of NUMS) {
    fields[n.name] = field(
      n.label,
      h("input", {
        type: "number",
        name: n.name,
        min: String(n.min),
        max: String(n.max),
        step: n.step,
        placeholder: n.placeholder,
        required: n.required,
        inputmode: "decimal",
        testid: `patient-${n.name.replace(/_/g, "-")}`,
      }),
      { unit: n.unit || undefined, hint: n.required ? undefined : "Optional." },
    );
  }
  fields.affected_side = field(
    "Affected side",
    h(
      "select",
      { name: "affected_side", testid: "patient-affected-side" },
      h("option", { value: "left" }, "Left"),
      h("option", { value: "right" }, "Right"),
    ),
  );
  fields.notes = field("Notes", h("textarea", { name: "notes", rows: "3", testid: "patient-notes" }), { hint: "Optional." });

  const submit = h("button", { type: "submit", class: "btn btn-primary", testid: "create-patient" }, "Create patient");
  const cancel = h("button", { type: "button", class: "btn", onclick: close }, "Cancel");

  const form = h(
    "form",
    { class: "card form-grid", novalidate: true, "aria-labelledby": "new-patient-title" },
    h("h2", { id: "new-patient-title" }, "New patient"),
    h("div", { class: "grid-2" }, Object.values(fields).map((f) => f.wrap)),
    msg.el,
    h("div", { class: "actions" }, submit, cancel),
  );

  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    msg.clear();
    Object.values(fields).forEach((f) => f.setError(null));
    const errors: Record<string, string> = {};
    const val = (k: string) => (fields[k].input as HTMLInputElement).value.trim();

    const code = val("code");
    const fullName = val("full_name");
    if (!code) errors.code = "Enter the patient code.";
    if (!fullName) errors.full_name = "Enter the patient's full name.";
    const body: PatientCreate = {
      code,
      full_name: fullName,
      height_m: NaN,
      mass_kg: NaN,
      forearm_length_m: NaN,
      affected_side: (fields.affected_side.input as HTMLSelectElement).value as AffectedSide,
    };
    if (val("notes")) body.notes = val("notes");
    for (const n of NUMS) {
      const input = fields[n.name].input as HTMLInputElement;
      const raw = input.value.trim();
      if (input.validity.badInput) {
        errors[n.name] = `${n.label} must be a number.`;
        continue;
      }
      if (!raw) {
        // an empty optional field is left out (the server keeps its default)
        if (n.required) errors[n.name] = `Enter the ${n.label.toLowerCase()}${n.unit ? ` in ${n.unit}` : ""}.`;
        continue;
      }
      const v = Number(raw);
      if (!Number.isFinite(v) || (n.integer && !Number.isInteger(v))) {
        errors[n.name] = `${n.label} must be ${n.integer ? "a whole number" : "a number"}.`;
      } else if (v < n.min || v > n.max) {
        errors[n.name] = `${n.label} must be between ${n.min} and ${n.max}${n.unit ? ` ${n.unit}` : ""}.`;
      } else {
        (body as unknown as Record<string, unknown>)[n.name] = v;
      }
    }
    const bad = Object.keys(errors);
    if (bad.length) {
      for (const k of bad) fields[k].setError(errors[k]);
      msg.error("Some values need attention: correct the highlighted fields and try again.");
      fields[bad[0]].input.focus();
      return;
    }

    submit.disabled = true;
    submit.textContent = "Creating…";
    try {
      const p = await ctx.app.api.createPatient(body);
      ctx.app.navigate(`/patients/${p.id}`);
    } catch (e) {
      if (e instanceof ApiError && e.fieldErrors.length) {
        let shown = false;
        for (const fe of e.fieldErrors) {
          if (fe.field && fields[fe.field]) {
            fields[fe.field].setError(fe.message);
            shown = true;
          }
        }
        msg.error(shown ? "The server refused some values: correct the highlighted fields and try again." : describeError(e));
      } else {
        msg.error(
          describeError(e, {
            409: "A patient with this code may already exist: search for it, or choose another code.",
          }),
        );
      }
    } finally {
      submit.disabled = false;
      submit.textContent = "Create patient";
    }
  });

  return form;
}

"""Controller registry: name -> control law, device kinds and parameter JSON Schema.

The backend lists these (``list_controllers``) to drive the dashboard forms and validates presets with
``make_params``; the runtime builds params, state and steps through the same entries.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from .params import ParameterError
from .tpi import controller as tpi
from .tpi.schema import make_tpi_params, params_schema as tpi_schema

__all__ = ["REGISTRY", "ControllerSpec", "ParameterError", "get", "list_controllers"]


@dataclass(frozen=True)
class ControllerSpec:
    """One control law. make_params(dict) validates against params_schema and returns the frozen params;
    initial_state(params) -> state; step(params, state, inputs, dt) -> (outputs, state)."""

    name: str
    title: str
    device_kinds: tuple[str, ...]
    params_schema: Mapping[str, Any]
    make_params: Callable[[Mapping[str, Any] | None], Any]
    initial_state: Callable[[Any], Any]
    step: Callable[..., tuple[Any, Any]]
    description: str = ""

    def describe(self) -> dict[str, Any]:
        """JSON-able summary for a REST endpoint."""
        return {"name": self.name, "title": self.title, "description": self.description,
                "device_kinds": list(self.device_kinds), "params_schema": copy.deepcopy(dict(self.params_schema))}


REGISTRY: dict[str, ControllerSpec] = {
    "tpi": ControllerSpec(
        name="tpi",
        title="TPI variable stiffness control",
        device_kinds=("pvsed",),
        params_schema=tpi_schema(),
        make_params=make_tpi_params,
        initial_state=tpi.initial_state,
        step=tpi.step,
        description=("sEMG-driven reference stiffness from the healthy arm, task performance index TPI blending "
                     "patient-in-charge, cooperation and robot-in-charge; position-based impedance and "
                     "backstepping position control (Yang, Guo et al., IEEE/ASME TMECH 2023)."),
    ),
}


def get(name: str) -> ControllerSpec:
    """The spec of a registered controller; ParameterError (a ValueError) if unknown."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ParameterError(f"unknown controller {name!r}; known: {', '.join(sorted(REGISTRY))}") from None


def list_controllers(device_kind: str | None = None) -> list[dict[str, Any]]:
    """JSON-able descriptions of the registered controllers, optionally only those for one device kind."""
    return [s.describe() for s in REGISTRY.values() if device_kind is None or device_kind in s.device_kinds]


def parameters_markdown() -> str:
    """docs/parameters.md, generated from the schemas (``python -m controllers.registry > docs/parameters.md``)."""
    lines = ["# Controller parameters", "",
             "Generated from the controllers' parameter schemas (`python -m controllers.registry > docs/parameters.md`;",
             "a test keeps this page equal to the code). Units as in the schema; the dashboard shows angles in",
             "degrees. *Group* is where the dashboard's form puts a parameter: **therapy** (set per session),",
             "**advanced** (research tuning), **model** (filled from the device's `info` and the patient's record",
             "unless given).", ""]
    for spec in REGISTRY.values():
        lines += [f"## {spec.name} — {spec.title}", "", spec.description, "",
                  f"Device kinds: {', '.join(spec.device_kinds)}.", "",
                  "| parameter | group | unit | default | minimum | maximum | meaning |",
                  "|---|---|---|---|---|---|---|"]
        for name, prop in spec.params_schema["properties"].items():
            def cell(key: str) -> str:
                value = prop.get(key)
                return "—" if value is None else f"{value:g}" if isinstance(value, float) else str(value)
            meaning = prop.get("description", "").replace("|", "\\|")  # a bar would end the table cell
            lines.append(f"| `{name}` | {prop.get('x-group', '')} | {prop.get('unit') or '—'} | {cell('default')} | "
                         f"{cell('minimum')} | {cell('maximum')} | {meaning} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(parameters_markdown(), end="")

"""The outcome of one conformance check, and the report of a whole run (table and JSON).

A check returns a :class:`CheckResult`: its name, whether it passed, a one-line human reason and the
numbers it measured (SI units; a ``_ms`` / ``_hz`` / ``_s`` suffix names the unit where it is not SI
base). Checks build it with :class:`Findings`, which collects problems as they are found, so the first
problem becomes the one-line reason and the rest stay in ``problems``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass
class CheckResult:
    name: str
    passed: bool
    detail: str  # one line: the first problem when failed, a summary of what was measured when passed
    measured: dict[str, Any] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    duration_s: float = 0.0  # wall time the check took, s
    required: bool = True  # False: advisory (a SHOULD of the contract); its failure shows as WARN

    @property
    def verdict(self) -> str:
        return "PASS" if self.passed else ("FAIL" if self.required else "WARN")

    def to_json(self) -> dict[str, Any]:
        return _json_safe(asdict(self))


class Findings:
    """Collects problems and measured numbers while a check runs; ``result()`` turns them into a result."""

    def __init__(self, name: str):
        self.name = name
        self.problems: list[str] = []
        self.measured: dict[str, Any] = {}

    def fail(self, problem: str) -> None:
        self.problems.append(problem)

    def expect(self, condition: bool, problem: str) -> bool:
        """Record ``problem`` unless ``condition`` holds; return ``condition``."""
        if not condition:
            self.problems.append(problem)
        return bool(condition)

    def measure(self, **values: Any) -> None:
        self.measured.update(values)

    @property
    def ok(self) -> bool:
        return not self.problems

    def result(self, summary: str) -> CheckResult:
        if self.problems:
            more = f" (+{len(self.problems) - 1} more)" if len(self.problems) > 1 else ""
            return CheckResult(self.name, False, self.problems[0] + more, self.measured, list(self.problems))
        return CheckResult(self.name, True, summary, self.measured)


def _json_safe(value: Any) -> Any:
    """NaN/inf become None (JSON has no such numbers); tuples become lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


def table(results: list[CheckResult], width: int = 120) -> str:
    """A fixed-width table: check, PASS/FAIL, wall time, one-line reason (cut to ``width`` characters)."""
    name_width = max([len("check")] + [len(r.name) for r in results])
    lines = [f"{'check':<{name_width}}  result  time    detail", "-" * min(width, name_width + 60)]
    for r in results:
        head = f"{r.name:<{name_width}}  {r.verdict:<6}  {r.duration_s:5.2f}s  "
        detail = r.detail if len(head) + len(r.detail) <= width else r.detail[: max(10, width - len(head) - 1)] + "…"
        lines.append(head + detail)
    passed = sum(r.passed for r in results)
    warned = sum(not r.passed and not r.required for r in results)
    lines.append(f"{passed}/{len(results)} checks passed" + (f", {warned} advisory failed (WARN)" if warned else ""))
    return "\n".join(lines)


def conforms(results: list[CheckResult], strict: bool = False) -> bool:
    """Every required check passed (``strict``: every check, advisory ones too)."""
    return all(r.passed or (not r.required and not strict) for r in results)


def report(device_id: str, results: list[CheckResult], strict: bool = False, **extra: Any) -> dict[str, Any]:
    """The machine-readable report written by ``--json``."""
    return _json_safe({
        "device_id": device_id,
        "passed": conforms(results, strict),
        "strict": strict,
        "failed_checks": [r.name for r in results if not r.passed and r.required],
        "warnings": [r.name for r in results if not r.passed and not r.required],
        **extra,
        "checks": [r.to_json() for r in results],
    })


def write_report(path: str, data: dict[str, Any]) -> None:
    with open(path, "w", encoding="utf-8") as handle:
        json.dump(data, handle, indent=2, allow_nan=False)
        handle.write("\n")

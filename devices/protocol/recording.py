"""The canonical recording file: CSV, one row per control tick, SI units (``docs/recording-format.md``).

Layout: ``#`` comment lines with ``key: value`` metadata, then a header of ``name [unit]`` cells in the
order of ``devices.protocol.columns`` (``t`` first), then the rows. ``mode`` is written as the mode's name;
a value that is not defined for the tick (NaN) is an empty cell. ``controllers.simulate --out`` writes it,
the backend's export writes the same, the replay adapter reads it, and :func:`read_csv` reads it back.
"""

from __future__ import annotations

import csv
import json
import math
import re
from typing import IO, Any, Iterable, Mapping, NamedTuple, Sequence

import numpy as np

from .columns import COLUMNS_BY_CONTROLLER, MODE, MODE_CODES, TIME, mode_name

FORMAT_VERSION = 1


def header(controller: str) -> list[str]:
    """Header cells, ``name [unit]`` (``mode`` without a unit: it holds names)."""
    cells = [f"{TIME.name} [{TIME.unit}]"]
    for column in COLUMNS_BY_CONTROLLER[controller]:
        cells.append(column.name if column.name == MODE.name else f"{column.name} [{column.unit}]")
    return cells


def _cell(value: float) -> str:
    return repr(float(value)) if math.isfinite(value) else ""


def write_csv(stream: IO[str], controller: str, t: Sequence[float], series: Mapping[str, Sequence[float]],
              metadata: Mapping[str, Any] | None = None) -> int:
    """Write a recording of ``controller``'s columns (series: name → per-tick values; a missing column is
    written empty; ``mode`` as codes) and return the number of rows. Floats keep full precision."""
    write_preamble(stream, controller, metadata)
    return write_rows(stream, controller, t, series)


def write_preamble(stream: IO[str], controller: str, metadata: Mapping[str, Any] | None = None) -> None:
    """The ``#`` metadata lines and the header row; then any number of :func:`write_rows` calls (a stream
    written piece by piece, e.g. chunk by chunk from the database)."""
    stream.write(f"# rehab recording, format {FORMAT_VERSION}\n")
    stream.write(f"# controller: {controller}\n")
    for key, value in (metadata or {}).items():
        if key == "controller":
            continue
        stream.write(f"# {key}: {value if isinstance(value, str) else json.dumps(value)}\n")
    csv.writer(stream, lineterminator="\n").writerow(header(controller))


def write_rows(stream: IO[str], controller: str, t: Sequence[float], series: Mapping[str, Sequence[float]]) -> int:
    """Rows of ``controller``'s columns after :func:`write_preamble`; returns how many."""
    names = [c.name for c in COLUMNS_BY_CONTROLLER[controller]]
    writer = csv.writer(stream, lineterminator="\n")
    empty = [math.nan] * len(t)
    columns = [series.get(name, empty) for name in names]
    mode_at = names.index(MODE.name)
    for k, time_s in enumerate(t):
        row = [repr(float(time_s))]
        for j, values in enumerate(columns):
            value = float(values[k])
            if j == mode_at:
                row.append(mode_name(value))
            else:
                row.append(_cell(value))
        writer.writerow(row)
    return len(t)


class RecordingError(ValueError):
    """A file that is not a readable recording (or one a reader cannot use); the message says where and why."""


# a header cell: ``name [unit]`` as written here, also ``name (unit)`` or a bare name from other tools
_HEADER_CELL = re.compile(r"^(?P<name>[^\[\(]+?)\s*(?:[\[\(](?P<unit>[^\]\)]*)[\]\)])?$")


def read_header(cells: Sequence[str], source: str, line: int) -> list[tuple[str, str | None]]:
    """(name, unit) of each cell of a header row (the unit None where a cell gives none). Raises
    :class:`RecordingError` naming ``source`` and ``line`` for a cell that is no column header or a name
    that appears twice."""
    columns: list[tuple[str, str | None]] = []
    for cell in cells:
        match = _HEADER_CELL.match(cell.strip())
        if not match:
            raise RecordingError(f"{source}: line {line}: cannot read column header {cell!r}")
        name = match["name"].strip()
        if any(name == seen for seen, _ in columns):
            raise RecordingError(f"{source}: line {line}: column {name!r} appears twice")
        columns.append((name, match["unit"]))
    return columns


class RecordingFile(NamedTuple):
    """A recording read back: ``controller``, the ``#`` metadata (values JSON-decoded where they are JSON),
    ``t`` (n,) s and ``series`` name → (n,) values in the header's order (``mode`` as codes, NaN for an
    empty cell); ``units`` name → unit as the header states it."""

    controller: str
    metadata: dict[str, Any]
    t: np.ndarray
    series: dict[str, np.ndarray]
    units: dict[str, str]


def _metadata_value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


def read_csv(lines: Iterable[str], source: str = "recording") -> RecordingFile:
    """Read what :func:`write_csv` wrote (lines of text, e.g. an open file): the inverse, bit for bit.
    Raises :class:`RecordingError` naming ``source`` and the line for anything else."""
    metadata: dict[str, Any] = {}
    names: list[str] | None = None
    units: dict[str, str] = {}
    rows: list[list[str]] = []
    for line_number, line in enumerate(lines, start=1):
        if line.lstrip().startswith("#"):  # comments are read whole: metadata values may hold commas
            text = line.lstrip()[1:].strip()
            if text.startswith("rehab recording, format "):
                metadata["format"] = _metadata_value(text.rsplit(" ", 1)[-1])
                continue
            key, colon, value = text.partition(":")
            if colon and names is None:
                metadata[key.strip()] = _metadata_value(value.strip())
            continue
        if not line.strip():
            continue
        row = next(csv.reader([line]))
        if names is None:
            columns = read_header(row, source, line_number)
            names = [name for name, _ in columns]
            units = {name: (unit or "").strip() for name, unit in columns}
            if names[0] != TIME.name:
                raise RecordingError(f"{source}: line {line_number}: the header must start with "
                                     f"'{TIME.name} [{TIME.unit}]', found {row[0]!r}")
            continue
        if len(row) != len(names):
            raise RecordingError(f"{source}: line {line_number}: {len(row)} fields, the header has {len(names)}")
        rows.append(row)
    if names is None:
        raise RecordingError(f"{source}: no header line; is this a recording (docs/recording-format.md)?")
    controller = str(metadata.pop("controller", ""))
    if controller not in COLUMNS_BY_CONTROLLER:
        raise RecordingError(f"{source}: '# controller:' names {controller or 'nothing'}; expected one of "
                             f"{', '.join(COLUMNS_BY_CONTROLLER)}")
    columns = list(zip(*rows)) if rows else [() for _ in names]

    def value(text: str, name: str, k: int) -> float:
        if not text:
            return math.nan
        if name == MODE.name:
            if text in MODE_CODES:
                return float(MODE_CODES[text])
            raise RecordingError(f"{source}: data row {k + 1}: mode {text!r} is not one of {', '.join(MODE_CODES)}")
        try:
            return float(text)
        except ValueError:
            raise RecordingError(f"{source}: data row {k + 1}: column {name!r} is not a number: {text!r}") from None

    data = {name: np.array([value(text.strip(), name, k) for k, text in enumerate(values)], dtype=float)
            for name, values in zip(names, columns)}
    t = data.pop(TIME.name)
    units.pop(TIME.name)
    return RecordingFile(controller=controller, metadata=metadata, t=t, series=data, units=units)


_INTRO = """# Recording format

One format for every session record: what `controllers.simulate --out` writes, what the backend's CSV
export returns, and what the replay adapter (`python -m devices.adapters.replay`) plays back as a live
device. `devices.protocol.recording.read_csv` reads any of them back bit for bit, and `python -m
controllers.simulate.plot FILE.csv` draws one as a figure. Generated from `devices/protocol/columns.py`
(`python -m devices.protocol.recording > docs/recording-format.md`; a test keeps this page equal to the
code).

## File layout

- UTF-8 CSV, comma-separated, one row per control tick (500 Hz on the simulators), SI units.
- First, comment lines starting with `#`: `# rehab recording, format {version}`, `# controller: NAME`, then
  `# key: value` metadata (device, patient, seed, parameters as JSON, fault). Readers skip `#` lines
  anywhere.
- Then the header: `name [unit]` per column, `t [s]` first, then the controller's columns in the order
  below. `mode` has no unit: it holds the mode's name (`patient_in_charge`, `cooperation`,
  `robot_in_charge`); on the bus and in the database it is the code 0, 1, 2.
- An empty cell is a value the law does not define at that tick (NaN in memory), for example `tau_h_i`
  on the cable arm, which has no force sensor, or any column before the law's first step.
- Floats are written with full precision (Python's `repr`), so a recording read back is bit-exact.

## Naming

Shared by every law, for each joint `i` (0-based, in the device's joint order): `q_ref_i` (reference),
`q_i` (measured), `q_cmd_i` (what the position loop tracks), `stiffness_i` (applied), `stiffness_ref_i`
(the law's reference stiffness), `tau_h_i` (the patient's torque), `tau_cmd_i` (commanded torque), and
`mode`. The TPI law adds `tpi`; prescribed performance adds `jsi_i`, `err_i`, `bound_i`; the 2-DOF
devices add the handle `x`, `y`, `x_ref`, `y_ref` (m) and the end-effector `force_x`, `force_y` (N);
`emg_<muscle>` are normalised sEMG envelopes (0…1), not raw sEMG (raw sEMG is a separate `.npy` file for
the replay). What `stiffness_i` measures depends on the law; its unit says which. For the two task-space
laws the index of `stiffness_i`, `err_i` and `bound_i` runs over the task axes x, y.

## Summary

`controllers.simulate` prints a JSON summary of the same record (`controllers/simulate/summary.py`):
`duration_s`, `mean_abs_error` (rad, per joint), `mean_stiffness`, `mean_stiffness_ref` (per index, the
columns' units), `mode_fractions`, `mean_abs_tau_cmd` (N·m, per joint), `mean_abs_error_xy` (m, 2-DOF),
`mean_tpi` (TPI), `max_bound_violation` (m, PPC: the largest |err_i| − bound_i; ≤ 0 means the error never
left its bound), `mean_jsi` (PPC), `realtime_factor`, `fault` and the run's `settings`.
"""


def format_markdown() -> str:
    """docs/recording-format.md, generated from the column definitions."""
    lines = [_INTRO.format(version=FORMAT_VERSION)]
    titles = {"tpi": "TPI on the PVSED (1 joint: elbow)",
              "stiffness_mapping": "Stiffness mapping on the end-effector robot (2 joints: shoulder, elbow)",
              "prescribed_performance": "Prescribed performance on the cable arm (2 joints: shoulder, elbow)"}
    for controller, columns in COLUMNS_BY_CONTROLLER.items():
        lines += [f"## {titles.get(controller, controller)}", "", f"Controller `{controller}`.", "",
                  "| column | unit | meaning |", "|---|---|---|",
                  f"| `{TIME.name}` | {TIME.unit} | {TIME.description} |"]
        for column in columns:
            unit = "name" if column.name == MODE.name else (column.unit if column.unit != "1" else "—")
            lines.append(f"| `{column.name}` | {unit} | {column.description.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(format_markdown(), end="")

"""Loading and checking the files a replay plays: a canonical recording CSV and a raw sEMG ``.npy``.

Recording CSV (the project's canonical recording format, ``devices.protocol.columns``; one row per recorded
control tick, comma-separated, UTF-8) — any controller's recording: TPI on the PVSED (1 DOF), the stiffness
mapping on the end-effector and prescribed performance on the cable arm (2 DOF):

- lines starting with ``#`` and blank lines are skipped anywhere (room for metadata);
- the first other line is the header: column names, each optionally followed by its unit in brackets,
  ``q_0``, ``q_0 (rad)`` or ``q_0 [rad]`` (the recorder writes ``name [unit]``). A unit that is given for a
  column the replay reads (the table below) must be the unit of ``devices.protocol.columns`` for that column
  (``·``, ``*``, ``.`` and spaces are ignored: ``N*m/rad`` is ``N·m/rad``), so a file exported in degrees or
  milliseconds is refused instead of replayed wrong;
- ``t`` (s) is required and must increase strictly from row to row; the rate need not be uniform;
- the number of joints is that of the ``q_i`` columns: ``q_0`` is required, ``q_1`` (with data) makes the
  recording 2-DOF (joints shoulder, elbow); a ``q_2`` or beyond is refused (no device has 3 joints);
- columns used (names and units from ``devices.protocol.columns``, exactly as the recorder writes them):

  ==========================  =========  ==================================================================
  column                      unit       becomes
  ==========================  =========  ==================================================================
  ``q_0`` (``q_1``)           rad        DeviceState.q[i] (required); DeviceState.qd[i] = dq_i/dt
  ``q_ref_0`` (``q_ref_1``)   rad        ReferenceState.q[i]; ReferenceState.qd[i] = its derivative (2 DOF:
                                         both or neither)
  *1 DOF only (TPI / PVSED)*
  ``q_motor_0``               rad        DeviceState.motor_q[0]; motor_qd[0] = its derivative
  ``stiffness_measured_0``    N·m/rad    DeviceState.stiffness[0] (the VSA's stiffness, as measured)
  ``tau_int_0``               N·m        DeviceState.interaction[0] (the spring torque)
  *2 DOF only (stiffness mapping / end-effector)*
  ``force_x``, ``force_y``    N          DeviceState.interaction = [Fx, Fy, 0] (the end-effector's
                                         3-axis handle force, z = 0; both or neither)
  ==========================  =========  ==================================================================

  Derivatives are ``numpy.gradient`` over ``t`` (central differences inside, one-sided at the ends).
  An optional column that is absent, or empty / NaN in every row (the backend writes NaN where a
  controller does not define a column), is not published. A used column must otherwise have a finite
  number in every row. Only the used columns are read as numbers: every other column (the controller's
  outputs: ``q_cmd_i``, ``stiffness_i``, ``tpi``, ``mode`` — its mode name as text —, ``tau_h_i``,
  ``emg_*`` …, and the table's columns of the other number of joints) is read over and listed as ignored:
  they are what a runtime computes, not what a device measures. The ``emg_*`` columns are normalised
  envelopes, not raw sEMG, so raw sEMG comes from a separate ``.npy`` (``--emg``).

Raw sEMG ``.npy`` (``numpy.save``): real numbers in mV, shape ``(samples,)`` for one channel or
``(channels, samples)`` (the EmgBlock layout), uniformly sampled at a rate given beside the file (the
shared ``biceps_bursts_1khz_mV.npy`` is 1000 Hz, one channel). Every sample must be finite.

Every refusal is a :class:`RecordingError` naming the file and the column, line, sample or shape at fault.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from devices.protocol.columns import COLUMNS_BY_CONTROLLER, JOINTS_2DOF, TIME
from devices.protocol.recording import RecordingError, read_header

MAX_DOF = 2
JOINT_NAMES: dict[int, list[str]] = {1: ["elbow"], 2: list(JOINTS_2DOF)}  # what the devices call their joints
REQUIRED: dict[int, tuple[str, ...]] = {1: (TIME.name, "q_0"), 2: (TIME.name, "q_0", "q_1")}
OPTIONAL: dict[int, tuple[str, ...]] = {
    1: ("q_motor_0", "stiffness_measured_0", "tau_int_0", "q_ref_0"),
    2: ("q_ref_0", "q_ref_1", "force_x", "force_y"),
}
TOGETHER: dict[int, tuple[tuple[str, ...], ...]] = {  # columns that hold data all or none (one message field)
    1: (),
    2: (("q_ref_0", "q_ref_1"), ("force_x", "force_y")),
}
USED: dict[int, tuple[str, ...]] = {dof: REQUIRED[dof] + OPTIONAL[dof] for dof in REQUIRED}
ALL_USED: tuple[str, ...] = tuple(dict.fromkeys(name for dof in sorted(USED) for name in USED[dof]))


def _used_units() -> dict[str, str]:
    """The unit of every column the replay reads, from every controller's columns; one unit per name."""
    units: dict[str, str] = {}
    for column in (TIME, *(c for columns in COLUMNS_BY_CONTROLLER.values() for c in columns)):
        if column.name in ALL_USED and units.setdefault(column.name, column.unit) != column.unit:
            raise AssertionError(f"column {column.name!r} has two units in devices.protocol.columns "
                                 f"({units[column.name]!r}, {column.unit!r}); the replay needs one")
    missing = [name for name in ALL_USED if name not in units]
    if missing:
        raise AssertionError(f"replay columns {', '.join(missing)} are not in devices.protocol.columns")
    return units


UNITS = _used_units()

_JOINT = re.compile(r"^q_(?P<i>\d+)$")


@dataclass(frozen=True)
class Recording:
    """A checked recording: ``t`` (n,) s as in the file, ``dof`` its number of joints, ``columns`` name →
    (n,) float64 in the units of ``devices.protocol.columns`` (only the used columns that hold data),
    ``ignored`` the other columns."""

    path: str
    t: np.ndarray
    columns: dict[str, np.ndarray]
    dof: int = 1
    ignored: list[str] = field(default_factory=list)

    @property
    def joint_names(self) -> list[str]:
        return list(JOINT_NAMES[self.dof])

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def rate_hz(self) -> float:
        """The recording's rate, Hz: 1 / the median sample interval."""
        return float(1.0 / np.median(np.diff(self.t)))


@dataclass(frozen=True)
class EmgRecording:
    """Raw sEMG: ``samples`` (channels, n) float64 mV at ``rate_hz``, channel names in row order."""

    path: str
    samples: np.ndarray
    rate_hz: float
    channels: list[str]

    @property
    def duration_s(self) -> float:
        return self.samples.shape[1] / self.rate_hz


def _unit_key(unit: str) -> str:
    return re.sub(r"[\s·*.]", "", unit)


def _header(path: str, line: int, row: list[str]) -> list[str]:
    names: list[str] = []
    for name, unit in read_header(row, path, line):
        if unit is not None and name in UNITS and _unit_key(unit) != _unit_key(UNITS[name]):
            raise RecordingError(f"{path}: column {name!r} is in {unit.strip()!r}; the replay expects "
                                 f"{UNITS[name]!r} (devices.protocol.columns)")
        joint = _JOINT.match(name)
        if joint and int(joint["i"]) >= MAX_DOF:
            raise RecordingError(f"{path}: line {line}: column {name!r}: the replay plays recordings of 1 or "
                                 f"{MAX_DOF} joints (q_0, q_1)")
        names.append(name)
    return names


def _number(path: str, line: int, name: str, text: str) -> float:
    text = text.strip()
    if not text:
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise RecordingError(f"{path}: line {line}: column {name!r} is not a number: {text!r}") from None


def load_csv(path: str | Path) -> Recording:
    """Read and check a recording CSV (format in the module docstring)."""
    path = str(path)
    try:
        handle = open(path, newline="", encoding="utf-8-sig")  # a BOM (spreadsheet export) is not part of the header
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open: {exc.strerror}") from None
    names: list[str] | None = None
    lines: list[int] = []  # the file line of each data row (what an editor shows), for the messages
    rows: list[list[str]] = []
    with handle:
        reader = csv.reader(handle)
        try:
            for row in reader:
                if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
                    continue
                if names is None:
                    names = _header(path, reader.line_num, row)
                    continue
                if len(row) != len(names):
                    raise RecordingError(f"{path}: line {reader.line_num}: {len(row)} fields, the header has "
                                         f"{len(names)}")
                lines.append(reader.line_num)
                rows.append(row)
        except UnicodeDecodeError:  # decoded in chunks: no line to point at
            raise RecordingError(f"{path}: not UTF-8 text") from None
        except csv.Error as exc:
            raise RecordingError(f"{path}: line {reader.line_num}: not CSV text ({exc})") from None
    if names is None:
        raise RecordingError(f"{path}: no header line (expected columns {', '.join(REQUIRED[1])} …)")
    for name in REQUIRED[1]:
        if name not in names:
            raise RecordingError(f"{path}: missing required column {name!r} (found: {', '.join(names)})")
    if len(rows) < 2:
        raise RecordingError(f"{path}: needs at least 2 samples, found {len(rows)}")

    def read(name: str) -> np.ndarray:  # only the used columns are parsed: the others may hold text (mode)
        index = names.index(name)
        return np.array([_number(path, line, name, row[index]) for line, row in zip(lines, rows)])

    def check_finite(name: str, values: np.ndarray) -> None:
        bad = ~np.isfinite(values)
        if bad.any():
            first = int(np.argmax(bad))
            text = rows[first][names.index(name)].strip() or "empty"
            raise RecordingError(f"{path}: line {lines[first]}: column {name!r} has no finite value ({text}); "
                                 f"it must have one in every row")

    data: dict[str, np.ndarray] = {}
    q_1 = read("q_1") if "q_1" in names else None
    dof = 2 if q_1 is not None and not np.isnan(q_1).all() else 1  # an all-empty q_1: a 1-DOF export
    for name in USED[dof]:
        if name not in names:
            continue
        values = q_1 if name == "q_1" else read(name)
        if name in OPTIONAL[dof] and np.isnan(values).all():
            continue  # exported as "not defined": the device does not publish it
        check_finite(name, values)
        data[name] = values
    for group in TOGETHER[dof]:
        present = [name for name in group if name in data]
        if present and len(present) < len(group):
            absent = [name for name in group if name not in data]
            raise RecordingError(f"{path}: column {absent[0]!r} is {'empty' if absent[0] in names else 'missing'} "
                                 f"but {present[0]!r} has data; a {dof}-DOF recording needs "
                                 f"{' and '.join(group)} together")

    t = data.pop(TIME.name)
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise RecordingError(f"{path}: line {lines[k]}: t = {t[k]:g} s does not increase (previous row "
                             f"t = {t[k - 1]:g} s); time must increase strictly")
    ignored = [name for name in names if name not in USED[dof]]
    return Recording(path=path, t=t, columns=data, dof=dof, ignored=ignored)


def load_npy(path: str | Path, rate_hz: float = 1000.0, channels: list[str] | None = None) -> EmgRecording:
    """Read and check a raw sEMG array (mV) sampled at ``rate_hz``; ``channels`` default ch0, ch1 …"""
    path = str(path)
    if not rate_hz > 0 or not math.isfinite(rate_hz):
        raise RecordingError(f"{path}: EMG rate must be a positive number of Hz, got {rate_hz:g}")
    try:
        array = np.load(path, allow_pickle=False)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot open: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise RecordingError(f"{path}: not a NumPy .npy array of numbers ({exc})") from None
    if not isinstance(array, np.ndarray):
        raise RecordingError(f"{path}: expected one array (.npy), found an archive of several (.npz)")
    if not (np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.floating)):
        raise RecordingError(f"{path}: samples must be real numbers (mV), found dtype {array.dtype}")
    if array.ndim == 1:
        array = array[np.newaxis, :]
    elif array.ndim != 2:
        raise RecordingError(f"{path}: expected shape (samples,) or (channels, samples), got {array.shape}")
    if array.size == 0:
        raise RecordingError(f"{path}: has no samples")
    if array.shape[0] > array.shape[1]:
        raise RecordingError(f"{path}: shape {array.shape} has more channels than samples; the layout is "
                             f"(channels, samples): save the transpose")
    samples = array.astype(np.float64)
    bad = ~np.isfinite(samples)
    if bad.any():
        channel, sample = (int(i[0]) for i in np.nonzero(bad))
        raise RecordingError(f"{path}: sample {sample} of channel {channel} is not finite")
    names = list(channels) if channels else [f"ch{i}" for i in range(samples.shape[0])]
    if len(names) != samples.shape[0]:
        raise RecordingError(f"{path}: {len(names)} channel names ({', '.join(names)}) for "
                             f"{samples.shape[0]} channels")
    if len(set(names)) != len(names):
        raise RecordingError(f"{path}: channel names must differ, got {', '.join(names)}")
    return EmgRecording(path=path, samples=samples, rate_hz=float(rate_hz), channels=names)

"""Loading and checking the files a replay plays: a canonical recording CSV and a raw sEMG ``.npy``.

Recording CSV (one row per recorded control tick, comma-separated, UTF-8):

- lines starting with ``#`` and blank lines are skipped anywhere (room for metadata);
- the first other line is the header: column names, each optionally followed by its unit in brackets,
  ``theta``, ``theta (rad)`` or ``theta [rad]``. A unit that is given must be the unit of
  ``devices.protocol.columns`` for that column (``·``, ``*``, ``.`` and spaces are ignored: ``N*m/rad`` is
  ``N·m/rad``), so a file exported in degrees or milliseconds is refused instead of replayed wrong;
- ``t`` (s) is required and must increase strictly from row to row; the rate need not be uniform;
- columns used (names from ``devices.protocol.columns.TPI_COLUMNS``, exactly as the backend exports them):

  ===================  =========  ============================================================
  column               unit       becomes
  ===================  =========  ============================================================
  ``theta``            rad        DeviceState.q[0] (required); DeviceState.qd[0] = dθ/dt of it
  ``theta_motor``      rad        DeviceState.motor_q[0]; motor_qd[0] = its derivative
  ``stiffness``        N·m/rad    DeviceState.stiffness[0]
  ``interaction``      N·m        DeviceState.interaction[0]
  ``theta_ref``        rad        ReferenceState.q[0]; ReferenceState.qd[0] = its derivative
  ===================  =========  ============================================================

  Derivatives are ``numpy.gradient`` over ``t`` (central differences inside, one-sided at the ends).
  An optional column that is absent, or empty / NaN in every row (the backend writes NaN where a
  controller does not define a column), is not published. A used column must otherwise have a finite
  number in every row. Every other column (the controller's outputs: ``tpi``, ``mode``, ``K_d``,
  ``emg_biceps`` …) is read over and listed as ignored: they are what a runtime computes, not what a
  device measures. The ``emg_*`` columns are normalised envelopes, not raw sEMG, so raw sEMG comes from
  a separate ``.npy`` (``--emg``).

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

from devices.protocol.columns import TIME, TPI_COLUMNS

UNITS = {column.name: column.unit for column in (TIME, *TPI_COLUMNS)}
REQUIRED = (TIME.name, "theta")
OPTIONAL = ("theta_motor", "stiffness", "interaction", "theta_ref")
USED = REQUIRED + OPTIONAL
assert set(USED) <= set(UNITS), "replay columns must exist in devices.protocol.columns"

_HEADER = re.compile(r"^(?P<name>[^\[\(]+?)\s*(?:[\[\(](?P<unit>[^\]\)]*)[\]\)])?$")


class RecordingError(ValueError):
    """A file that cannot be replayed; the message says where and why."""


@dataclass(frozen=True)
class Recording:
    """A checked recording: ``t`` (n,) s as in the file, ``columns`` name → (n,) float64 in the units of
    ``devices.protocol.columns`` (only the used columns that hold data), ``ignored`` the other columns."""

    path: str
    t: np.ndarray
    columns: dict[str, np.ndarray]
    ignored: list[str] = field(default_factory=list)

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
    for cell in row:
        match = _HEADER.match(cell.strip())
        if not match:
            raise RecordingError(f"{path}: line {line}: cannot read column header {cell!r}")
        name, unit = match["name"].strip(), match["unit"]
        if name in names:
            raise RecordingError(f"{path}: line {line}: column {name!r} appears twice")
        if unit is not None and name in USED and _unit_key(unit) != _unit_key(UNITS[name]):
            raise RecordingError(f"{path}: column {name!r} is in {unit.strip()!r}; the replay expects "
                                 f"{UNITS[name]!r} (devices.protocol.columns)")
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
        raise RecordingError(f"{path}: no header line (expected columns {', '.join(REQUIRED)} …)")
    for name in REQUIRED:
        if name not in names:
            raise RecordingError(f"{path}: missing required column {name!r} (found: {', '.join(names)})")
    if len(rows) < 2:
        raise RecordingError(f"{path}: needs at least 2 samples, found {len(rows)}")

    data: dict[str, np.ndarray] = {}
    for name in USED:
        if name not in names:
            continue
        index = names.index(name)
        values = np.array([_number(path, line, name, row[index]) for line, row in zip(lines, rows)])
        bad = ~np.isfinite(values)
        if name in OPTIONAL and np.isnan(values).all():
            continue  # exported as "not defined": the device does not publish it
        if bad.any():
            first = int(np.argmax(bad))
            raise RecordingError(f"{path}: line {lines[first]}: column {name!r} has no finite value "
                                 f"({rows[first][index].strip() or 'empty'}); it must have one in every row")
        data[name] = values

    t = data.pop(TIME.name)
    steps = np.diff(t)
    if (steps <= 0).any():
        k = int(np.argmax(steps <= 0)) + 1
        raise RecordingError(f"{path}: line {lines[k]}: t = {t[k]:g} s does not increase (previous row "
                             f"t = {t[k - 1]:g} s); time must increase strictly")
    ignored = [name for name in names if name not in USED]
    return Recording(path=path, t=t, columns=data, ignored=ignored)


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

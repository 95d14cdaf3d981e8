"""On-disk spool of a session's telemetry batches and events, so the backend can fill any gap after an outage.

Two append-only files per session (``<id>.spool`` for telemetry, ``<id>.events.spool`` for events): each
record is a 4-byte little-endian length and the encoded message (the bus codec's bytes, so what is replayed
is exactly what was published). An index of seq → file offset is kept in memory; a restarted runtime
rebuilds it by scanning the file, ignoring a torn last record.

A catch-up read comes in two steps: :meth:`Spool.locate` finds the records (the index only, microseconds:
done under the owner's lock, which its appends share), :meth:`SpoolSlice.read` reads and decodes them from
the files by path (milliseconds for a long outage: done outside that lock, so the control loop that appends
every telemetry batch never waits for it). Records are appended whole and flushed before their offset is
indexed, so every located record is on disk.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import NamedTuple

from devices.protocol import SessionEvent, TelemetryBatch, decode, encode, keys

_LENGTH = struct.Struct("<I")


class _RecordLog:
    """One append-only file of length-prefixed messages of one bus key, indexed by their ``seq``."""

    def __init__(self, path: Path, key: str):
        self.path, self.key = path, key
        self.offsets: dict[int, int] = {}
        self._rebuild_index()
        self._file = open(self.path, "ab")

    def _rebuild_index(self) -> None:
        if not self.path.exists():
            return
        with open(self.path, "rb") as handle:
            offset = 0
            while header := handle.read(_LENGTH.size):
                if len(header) < _LENGTH.size:
                    break
                (length,) = _LENGTH.unpack(header)
                payload = handle.read(length)
                if len(payload) < length:
                    break  # a torn last record (killed mid-write) is ignored
                self.offsets[decode(self.key, payload).seq] = offset
                offset += _LENGTH.size + length

    @property
    def last_seq(self) -> int:
        return max(self.offsets, default=-1)

    def append(self, message) -> None:
        payload = encode(message)
        offset = self._file.tell()
        self._file.write(_LENGTH.pack(len(payload)) + payload)
        self._file.flush()  # survives a kill of this process; fsync is left to the OS
        self.offsets[message.seq] = offset  # indexed once on disk: a located record can be read at once

    def locate(self, from_seq: int, max_records: int) -> list[int]:
        """File offsets of the records from ``from_seq`` on, in seq order, at most ``max_records``."""
        return [self.offsets[seq] for seq in sorted(seq for seq in self.offsets if seq >= from_seq)[:max_records]]

    def read_from(self, from_seq: int, max_records: int) -> list:
        return read_records(self.path, self.key, self.locate(from_seq, max_records))

    def close(self) -> None:
        self._file.close()


def read_records(path: Path, key: str, offsets: list[int]) -> list:
    """Decode the records of one spool file at ``offsets`` (from :meth:`_RecordLog.locate`); reads the file by
    its path, so it needs no lock and works after the spool has been closed."""
    records = []
    if not offsets:
        return records
    with open(path, "rb") as handle:
        for offset in offsets:
            handle.seek(offset)
            (length,) = _LENGTH.unpack(handle.read(_LENGTH.size))
            records.append(decode(key, handle.read(length)))
    return records


class SpoolSlice(NamedTuple):
    """Located records of one session (:meth:`Spool.locate`), to be read with :meth:`read`: the file, bus key
    and offsets of its telemetry batches and of its events, and the last seq of each when located."""

    session_id: str
    telemetry: tuple[Path, str, list[int]]
    events: tuple[Path, str, list[int]]
    last_seq: int
    last_event_seq: int

    def read(self) -> tuple[list[TelemetryBatch], list[SessionEvent]]:
        """(batches, events) decoded from the files, in seq order."""
        return read_records(*self.telemetry), read_records(*self.events)


class Spool:
    def __init__(self, directory: Path, session_id: str):
        directory.mkdir(parents=True, exist_ok=True)
        self.session_id = keys.check_id(session_id)
        self.path = directory / f"{session_id}.spool"
        self._telemetry = _RecordLog(self.path, keys.session_telemetry(session_id))
        self._events = _RecordLog(directory / f"{session_id}.events.spool", keys.session_events(session_id))

    @staticmethod
    def exists(directory: Path, session_id: str) -> bool:
        return (directory / f"{keys.check_id(session_id)}.spool").exists()

    @property
    def last_seq(self) -> int:
        return self._telemetry.last_seq

    @property
    def last_event_seq(self) -> int:
        return self._events.last_seq

    def append(self, batch: TelemetryBatch) -> None:
        self._telemetry.append(batch)

    def append_event(self, event: SessionEvent) -> None:
        self._events.append(event)

    def read_from(self, from_seq: int, max_batches: int) -> list[TelemetryBatch]:
        return self._telemetry.read_from(from_seq, max_batches)

    def locate(self, from_seq: int, max_batches: int, from_event_seq: int = -1) -> SpoolSlice:
        """Where the batches from ``from_seq`` (at most ``max_batches``) and the events from ``from_event_seq``
        (none when negative) are, without reading them (module docstring)."""
        t, e = self._telemetry, self._events
        events = e.locate(from_event_seq, len(e.offsets)) if from_event_seq >= 0 else []
        return SpoolSlice(self.session_id, (t.path, t.key, t.locate(from_seq, max_batches)), (e.path, e.key, events),
                          self.last_seq, self.last_event_seq)

    def close(self) -> None:
        self._telemetry.close()
        self._events.close()

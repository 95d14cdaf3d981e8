"""On-disk spool of a session's telemetry batches and events, so the backend can fill any gap after an outage.

Two append-only files per session (``<id>.spool`` for telemetry, ``<id>.events.spool`` for events): each
record is a 4-byte little-endian length and the encoded message (the bus codec's bytes, so what is replayed
is exactly what was published). An index of seq → file offset is kept in memory; a restarted runtime
rebuilds it by scanning the file, ignoring a torn last record.
"""

from __future__ import annotations

import struct
from pathlib import Path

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
        self.offsets[message.seq] = self._file.tell()
        self._file.write(_LENGTH.pack(len(payload)) + payload)
        self._file.flush()  # survives a kill of this process; fsync is left to the OS

    def read_from(self, from_seq: int, max_records: int) -> list:
        wanted = sorted(seq for seq in self.offsets if seq >= from_seq)[:max_records]
        records = []
        with open(self.path, "rb") as handle:
            for seq in wanted:
                handle.seek(self.offsets[seq])
                (length,) = _LENGTH.unpack(handle.read(_LENGTH.size))
                records.append(decode(self.key, handle.read(length)))
        return records

    def close(self) -> None:
        self._file.close()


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

    def events_from(self, from_seq: int) -> list[SessionEvent]:
        return self._events.read_from(from_seq, len(self._events.offsets))

    def close(self) -> None:
        self._telemetry.close()
        self._events.close()

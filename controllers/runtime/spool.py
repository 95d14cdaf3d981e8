"""On-disk spool of a session's telemetry batches, so the backend can fill any gap after an outage.

One append-only file per session: each record is a 4-byte little-endian length and the encoded
``TelemetryBatch`` (the bus codec's bytes, so what is replayed is exactly what was published). An index
of seq → file offset is kept in memory; a restarted runtime rebuilds it by scanning the file.
"""

from __future__ import annotations

import struct
from pathlib import Path

from devices.protocol import TelemetryBatch, decode, encode, keys

_LENGTH = struct.Struct("<I")


class Spool:
    def __init__(self, directory: Path, session_id: str):
        directory.mkdir(parents=True, exist_ok=True)
        self.session_id = session_id
        self.path = directory / f"{keys.check_id(session_id)}.spool"
        self._offsets: dict[int, int] = {}
        self._rebuild_index()
        self._file = open(self.path, "ab")

    def _rebuild_index(self) -> None:
        if not self.path.exists():
            return
        key = keys.session_telemetry(self.session_id)
        with open(self.path, "rb") as handle:
            offset = 0
            while header := handle.read(_LENGTH.size):
                if len(header) < _LENGTH.size:
                    break
                (length,) = _LENGTH.unpack(header)
                payload = handle.read(length)
                if len(payload) < length:
                    break  # a torn last record (killed mid-write) is ignored
                batch = decode(key, payload)
                self._offsets[batch.seq] = offset
                offset += _LENGTH.size + length

    @property
    def last_seq(self) -> int:
        return max(self._offsets, default=-1)

    def append(self, batch: TelemetryBatch) -> None:
        payload = encode(batch)
        self._offsets[batch.seq] = self._file.tell()
        self._file.write(_LENGTH.pack(len(payload)) + payload)
        self._file.flush()  # survives a kill of this process; fsync is left to the OS

    def read_from(self, from_seq: int, max_batches: int) -> list[TelemetryBatch]:
        wanted = sorted(seq for seq in self._offsets if seq >= from_seq)[:max_batches]
        key = keys.session_telemetry(self.session_id)
        batches = []
        with open(self.path, "rb") as handle:
            for seq in wanted:
                handle.seek(self._offsets[seq])
                (length,) = _LENGTH.unpack(handle.read(_LENGTH.size))
                batches.append(decode(key, handle.read(length)))
        return batches

    def close(self) -> None:
        self._file.close()

"""The runtime's telemetry spool: what was appended comes back, also after a restart and a torn write."""

from __future__ import annotations

from devices.protocol import TelemetryBatch

from controllers.runtime.spool import Spool


def _batch(seq: int) -> TelemetryBatch:
    return TelemetryBatch(session_id="7", seq=seq, t=[seq * 0.02, seq * 0.02 + 0.002],
                          series={"theta": [float(seq), float(seq) + 0.5]})


def test_batches_come_back_from_a_seq_on(tmp_path):
    spool = Spool(tmp_path, "7")
    for seq in range(10):
        spool.append(_batch(seq))
    assert spool.last_seq == 9
    assert [b.seq for b in spool.read_from(4, 3)] == [4, 5, 6]
    assert spool.read_from(4, 3)[0] == _batch(4)
    spool.close()


def test_a_restarted_runtime_reads_the_spool_back_and_ignores_a_torn_record(tmp_path):
    spool = Spool(tmp_path, "7")
    for seq in range(5):
        spool.append(_batch(seq))
    spool.close()
    with open(spool.path, "ab") as handle:  # a kill in the middle of a write
        handle.write(b"\x40\x00\x00\x00partial")
    again = Spool(tmp_path, "7")
    assert again.last_seq == 4
    assert [b.seq for b in again.read_from(0, 100)] == [0, 1, 2, 3, 4]
    again.close()

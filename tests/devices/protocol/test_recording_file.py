"""Reading a recording back (``devices.protocol.recording.read_csv``): the inverse of ``write_csv`` bit for
bit, and a clear refusal, naming the line, of anything that is not a recording."""

from __future__ import annotations

import io

import numpy as np
import pytest

from controllers.simulate import run
from devices.protocol.columns import column_names
from devices.protocol.recording import FORMAT_VERSION, RecordingError, read_csv, write_csv


@pytest.mark.parametrize("controller", ["tpi", "stiffness_mapping", "prescribed_performance"])
def test_what_write_csv_wrote_reads_back_bit_for_bit(controller):
    record = run(controller, seconds=0.5, seed=2)
    metadata = {**record.settings, "fault": "none", "note": "commas, colons: kept"}
    stream = io.StringIO()
    write_csv(stream, controller, record.t, record.series, metadata)
    back = read_csv(io.StringIO(stream.getvalue()))
    assert back.controller == controller
    assert back.metadata == {"format": FORMAT_VERSION, **{k: v for k, v in metadata.items() if k != "controller"}}
    np.testing.assert_array_equal(back.t, record.t)
    assert list(back.series) == column_names(controller)
    for name, values in record.series.items():
        np.testing.assert_array_equal(back.series[name], values, err_msg=name)  # NaN where NaN was written


def _recording(*rows: str, controller: str = "tpi") -> io.StringIO:
    names = ["t [s]"] + [f"{n} [x]" if n != "mode" else n for n in column_names(controller)]
    return io.StringIO("\n".join([f"# controller: {controller}", ",".join(names), *rows]) + "\n")


def test_refusals_name_the_line_and_the_fault():
    width = len(column_names("tpi"))
    with pytest.raises(RecordingError, match=r"line 3: 2 fields, the header has"):
        read_csv(_recording("0.0,1.0"))
    row = ["0.0"] + [""] * width
    row[1 + column_names("tpi").index("mode")] = "sleeping"
    with pytest.raises(RecordingError, match=r"mode 'sleeping' is not one of patient_in_charge"):
        read_csv(_recording(",".join(row)))
    with pytest.raises(RecordingError, match=r"names nothing; expected one of tpi"):
        read_csv(io.StringIO("t [s],q_0 [rad]\n0.0,1.0\n"))
    with pytest.raises(RecordingError, match=r"no header line"):
        read_csv(io.StringIO("# controller: tpi\n"))
    with pytest.raises(RecordingError, match=r"line 1: the header must start with 't \[s\]'"):
        read_csv(io.StringIO("q_0 [rad],t [s]\n"))
    with pytest.raises(RecordingError, match=r"line 2: column 'q_0' appears twice"):
        read_csv(io.StringIO("# controller: tpi\nt [s],q_0 [rad],q_0 [rad]\n"))
    with pytest.raises(RecordingError, match=r"line 1: cannot read column header '\[rad\]'"):
        read_csv(io.StringIO("t [s],[rad]\n"))

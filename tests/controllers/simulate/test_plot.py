"""The figure of a recording (``controllers.simulate.plot``): the lines drawn are the recording's columns,
the mode strip is the recorded modes, and both ways in — ``--plot`` on a run, ``python -m
controllers.simulate.plot`` on a recording file — write a picture."""

from __future__ import annotations

import subprocess
import sys

import matplotlib.pyplot as plt
import numpy as np
import pytest

from controllers.simulate import plot, run
from controllers.simulate.__main__ import main
from devices.protocol.columns import MODE_CODES

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _lines(ax) -> dict[str, np.ndarray]:
    return {line.get_label(): np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()}


def _axis(fig, ylabel_start: str):
    matches = [ax for ax in fig.axes if ax.get_ylabel().startswith(ylabel_start)]
    assert len(matches) == 1, [ax.get_ylabel() for ax in fig.axes]
    return matches[0]


@pytest.fixture(scope="module")
def runs():
    return {controller: run(controller, seconds=1.5, seed=1)
            for controller in ("tpi", "stiffness_mapping", "prescribed_performance")}


def test_the_panels_follow_the_columns_each_law_records(runs):
    expected = {
        "tpi": ["joint angle", "stiffness", "torque", "index", "sEMG"],
        "stiffness_mapping": ["joint angle", "handle", "stiffness", "torque", "index", "sEMG"],
        "prescribed_performance": ["joint angle", "handle", "error", "stiffness", "torque", "index", "sEMG"],
    }
    for controller, record in runs.items():
        fig = plot.draw(controller, record.t, record.series)
        try:
            assert [ax.get_ylabel().split(" (")[0] for ax in fig.axes] == expected[controller], controller
        finally:
            plt.close(fig)


def test_the_lines_are_the_recorded_values_in_the_panels_units(runs):
    record = runs["prescribed_performance"]
    fig = plot.draw("prescribed_performance", record.t, record.series)
    try:
        tracking = _lines(_axis(fig, "joint angle"))
        for i in range(2):
            np.testing.assert_array_equal(tracking[f"q_{i}"], np.degrees(record.series[f"q_{i}"]))
            np.testing.assert_array_equal(tracking[f"q_ref_{i}"], np.degrees(record.series[f"q_ref_{i}"]))
        assert not any(name.startswith("q_cmd") for name in tracking)  # PPC tracks the reference itself
        error = _lines(_axis(fig, "error"))
        np.testing.assert_array_equal(error["err_1"], 1e3 * record.series["err_1"])
        assert _axis(fig, "stiffness").get_ylabel() == "stiffness (N·m)"  # the column's unit for this law
        torque = _lines(_axis(fig, "torque"))
        np.testing.assert_array_equal(torque["tau_cmd_0"], record.series["tau_cmd_0"])
        assert "tau_h_0" not in torque  # NaN throughout on the cable arm (no force sensor): not drawn
        np.testing.assert_array_equal(_lines(_axis(fig, "index"))["jsi_0"], record.series["jsi_0"])
        np.testing.assert_array_equal(_lines(_axis(fig, "sEMG"))["biceps"], record.series["emg_biceps"])
    finally:
        plt.close(fig)


def test_mode_spans_are_the_stretches_of_one_recorded_mode():
    t = np.arange(9.0)
    codes = np.array([np.nan, np.nan, 0, 0, 1, 1, 1, 2, 2], dtype=float)
    assert plot.mode_spans(t, codes) == [(2.0, 4.0, "patient_in_charge"), (4.0, 7.0, "cooperation"),
                                         (7.0, 8.0, "robot_in_charge")]
    assert plot.mode_spans(t, np.full(9, np.nan)) == []
    assert plot.mode_spans(t[:0], codes[:0]) == []


def test_the_mode_strip_is_coloured_by_the_recorded_modes(runs):
    record = runs["tpi"]
    fig = plot.draw("tpi", record.t, record.series)
    try:
        strips = [patch for patch in _axis(fig, "index").patches]
        spans = plot.mode_spans(record.t, record.series["mode"])
        assert spans and len(strips) == len(spans)
        names = {code: name for name, code in MODE_CODES.items()}
        recorded = {names[int(c)] for c in record.series["mode"] if np.isfinite(c)}
        assert {mode for _, _, mode in spans} == recorded
    finally:
        plt.close(fig)


def test_a_run_and_its_recording_file_each_give_a_picture(tmp_path):
    csv_path, png_path = tmp_path / "run.csv", tmp_path / "run.png"
    assert main(["--controller", "tpi", "--duration", "1", "--quiet", "--out", str(csv_path),
                 "--plot", str(png_path)]) == 0
    assert png_path.read_bytes()[:8] == PNG_MAGIC
    again = tmp_path / "again.svg"
    done = subprocess.run([sys.executable, "-m", "controllers.simulate.plot", str(csv_path), "-o", str(again)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(again)
    assert again.read_text(encoding="utf-8").lstrip().startswith("<?xml")


def test_a_file_that_is_not_a_recording_is_refused_with_what_is_wrong(tmp_path):
    bad = tmp_path / "notes.csv"
    bad.write_text("name,age\nann,3\n", encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "controllers.simulate.plot", str(bad)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2
    assert "line 1" in done.stderr and "t [s]" in done.stderr
    assert not (tmp_path / "notes.png").exists()


def test_a_figure_format_matplotlib_cannot_write_is_refused_before_the_run(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["--duration", "1", "--quiet", "--out", str(out), "--plot", str(tmp_path / "run.xyz")]) == 2
    assert "cannot write a figure as 'xyz'; name it .png, .svg or .pdf" in capsys.readouterr().err
    assert not out.exists()  # refused before anything ran

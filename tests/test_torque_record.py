"""Measured torque record: interpolation, offset, end behaviour, file errors."""
import math

import numpy as np
import pytest

from cosimshaft.physics.torque_record import RecordRangeError, TorqueRecord, read_csv_columns


def write(path, text):
    path.write_text(text)
    return path


def cubic(t):
    return 100.0 + 40.0 * t - 300.0 * t ** 2 + 900.0 * t ** 3


@pytest.fixture
def cubic_file(tmp_path):
    # non-uniform sample times on a cubic polynomial; omega linear in t
    t = np.array([0.0, 0.05, 0.11, 0.2, 0.26, 0.33, 0.4])
    lines = ["# cubic test record", "", "time [s], T_meas [N.m], omega_meas [rad/s]"]
    lines += [f"{a:.17g}, {cubic(a):.17g}, {150 + 10 * a:.17g}" for a in t]
    return write(tmp_path / "cubic.csv", "\n".join(lines) + "\n"), t


def test_linear_interpolation_midpoints(cubic_file):
    # Reference: the arithmetic mean of neighbouring samples at their time midpoint.
    path, t = cubic_file
    rec = TorqueRecord.from_csv(path, interpolation="linear")
    mid = 0.5 * (t[1:] + t[:-1])
    np.testing.assert_allclose(rec.torque(mid), 0.5 * (cubic(t[1:]) + cubic(t[:-1])), rtol=1e-12)
    np.testing.assert_allclose(rec.omega(mid), 150 + 10 * mid, rtol=1e-12)
    assert rec.torque(t[2]) == pytest.approx(cubic(t[2]), rel=1e-12)
    assert isinstance(rec.torque(0.1), float)


def test_cubic_not_a_knot_reproduces_cubic_polynomial(cubic_file):
    # Reference: the polynomial itself -- a not-a-knot spline reproduces any cubic exactly
    # (a natural or clamped spline would not).
    path, t = cubic_file
    rec = TorqueRecord.from_csv(path, interpolation="cubic")
    q = np.linspace(0.0, 0.4, 97)
    np.testing.assert_allclose(rec.torque(q), cubic(q), rtol=1e-10)
    lin = TorqueRecord.from_csv(path, interpolation="linear")
    assert np.max(np.abs(lin.torque(q) - cubic(q))) > 0.1  # linear cannot


def test_hold_is_zero_order(tmp_path):
    # Reference: the last sample at or before the time, written out by hand.
    p = write(tmp_path / "steps.csv", "time,T_meas\n0,1\n0.1,5\n0.3,-2\n0.6,7\n")
    rec = TorqueRecord.from_csv(p, interpolation="hold")
    q = np.array([0.0, 0.05, 0.1, 0.1 + 1e-6, 0.29999, 0.3, 0.45, 0.6])
    np.testing.assert_array_equal(rec.torque(q), [1, 1, 5, 5, 5, -2, -2, 7])
    # a time landing on a sample through round-off (0.1 + 0.2) counts as that sample
    assert rec.torque(0.1 + 0.2) == -2
    assert not rec.has_omega
    np.testing.assert_array_equal(rec.omega(q), np.zeros(q.size))


def test_time_offset_shifts_the_record(cubic_file):
    # Reference: the signal evaluated at t - offset.
    path, _ = cubic_file
    rec = TorqueRecord.from_csv(path, interpolation="cubic", time_offset=0.25)
    q = np.linspace(0.25, 0.65, 41)
    np.testing.assert_allclose(rec.torque(q), cubic(q - 0.25), rtol=1e-10)
    assert rec.torque(0.0) == pytest.approx(cubic(0.0))  # before the start: first value held


def test_end_hold_repeat_error(tmp_path):
    p = write(tmp_path / "saw.csv", "time,T_meas,omega_meas [rpm]\n0,0,1486\n1,10,1496\n2,0,1486\n")
    hold = TorqueRecord.from_csv(p, end="hold")
    assert hold.torque(5.0) == 0.0 and hold.torque(-1.0) == 0.0
    assert hold.torque(1.5) == pytest.approx(5.0)
    assert hold.omega(1.0) == pytest.approx(1496 * 2 * math.pi / 60)  # rpm -> rad/s
    # Reference for repeat: the triangle wave of period 2 s, by hand
    rep = TorqueRecord.from_csv(p, end="repeat")
    q = np.array([2.5, 3.0, 4.25, 101.0, -0.5])
    np.testing.assert_allclose(rep.torque(q), [5.0, 10.0, 2.5, 10.0, 5.0], rtol=1e-12)
    err = TorqueRecord.from_csv(p, end="error", time_offset=0.5)
    assert err.torque(2.5) == pytest.approx(0.0)  # exactly at the end: allowed
    with pytest.raises(RecordRangeError) as exc:
        err.torque(np.array([1.0, 2.75]))
    msg = str(exc.value)
    assert "2.75 s" in msg and "past the end" in msg and "length 2 s" in msg and "saw.csv" in msg
    with pytest.raises(RecordRangeError, match="before the start"):
        err.torque(0.25)


def test_units_in_header(tmp_path):
    # Reference: unit factors ms -> s, kN.m -> N.m, rpm -> rad/s.
    p = write(tmp_path / "units.csv", "omega_meas [rpm],time [ms],T_meas [kN.m]\n60,0,1.5\n120,10,2.5\n")
    rec = TorqueRecord.from_csv(p)
    np.testing.assert_allclose(rec.time, [0.0, 0.01])
    np.testing.assert_allclose(rec.T_meas, [1500.0, 2500.0])
    np.testing.assert_allclose(rec.omega_meas, [2 * math.pi, 4 * math.pi])


@pytest.mark.parametrize("text, line, words", [
    ("time,T_meas\n0,1\n0.1,x2\n", 3, "non-numeric cell 'x2' in column 'T_meas'"),
    ("# c\ntime,T_meas,omega_meas\n0,1,2\n0.1,2\n", 4, "too few columns"),
    ("time,T_meas\n0,1\n0.1,2,3\n", 3, "too many columns"),
    ("time,T_meas\n0,1\n0.2,2\n0.2,3\n", 4, "not greater than the previous"),
    ("time,T_meas\n0,1\n0.2,2\n0.1,3\n", 4, "not greater than the previous"),
    ("# only one\ntime,T_meas\n0,1\n", 3, "1 data row(s)"),
    ("time,T_meas\n", 1, "0 data row(s)"),
    ("time,torque\n0,1\n1,2\n", 1, "required column(s) T_meas"),
    ("time [h],T_meas\n0,1\n1,2\n", 1, "unit [h]"),
    ("time,T_meas\n0,nan\n1,2\n", 2, "not finite"),
    ("time,time,T_meas\n0,0,1\n1,1,2\n", 1, "appears twice"),
    ("# nothing\n", 1, "no header"),
])
def test_bad_file_names_file_and_line(tmp_path, text, line, words):
    p = write(tmp_path / "bad_record.csv", text)
    with pytest.raises(ValueError) as exc:
        TorqueRecord.from_csv(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}, line {line}:"), msg
    assert words in msg, msg


def test_missing_file_and_bad_options(tmp_path):
    with pytest.raises(ValueError, match="absent.csv"):
        TorqueRecord.from_csv(tmp_path / "absent.csv")
    p = write(tmp_path / "ok.csv", "time,T_meas\n0,1\n1,2\n")
    with pytest.raises(ValueError, match="linear | cubic | hold"):
        TorqueRecord.from_csv(p, interpolation="spline")
    with pytest.raises(ValueError, match="hold | repeat | error"):
        TorqueRecord.from_csv(p, end="wrap")


def test_generic_reader_reports_line_numbers(tmp_path):
    p = write(tmp_path / "g.csv", "\n# a\n a , b [bar]\n1,2\n\n3,4\n")
    cols = read_csv_columns(p, default_units={r"b": {"Pa": 1.0, "bar": 1e5}})
    assert cols.header_line == 3
    np.testing.assert_array_equal(cols.lines, [4, 6])
    np.testing.assert_allclose(cols.data["b"], [2e5, 4e5])
    assert cols.units == {"a": "", "b": "bar"}


def test_reading_a_long_record_takes_memory_of_the_order_of_the_file(tmp_path):
    """100 000 rows: the reader's peak allocation (tracemalloc: the Python and numpy heaps,
    independent of the machine) stays within 3x the file's size. Before: the whole text
    and a list of floats per row, ≈ 400 B a row (968 MB for 2 million rows)."""
    import tracemalloc

    from cosimshaft.physics.torque_record import read_csv_columns

    p = tmp_path / "long.csv"
    n = 100_000
    t = np.arange(n) * 1e-4
    with open(p, "w") as fh:
        fh.write("time [s],T_meas [N.m],omega_meas [rad/s]\n")
        np.savetxt(fh, np.column_stack([t, 3000 + 500 * np.sin(t), 155.6 + np.cos(t)]), delimiter=",", fmt="%.9g")
    size = p.stat().st_size
    tracemalloc.start()
    cols = read_csv_columns(p, required=("time", "T_meas"))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert cols.data["T_meas"].size == n and cols.lines[-1] == n + 1
    assert peak <= 3 * size, (peak, size)

"""A bad torque record gives one error naming the file and the line (issue: missing
columns, non-monotonic time, NaN rows, wrong units header), in the reader, in the
plausibility check against the run and from ``cosimshaft validate`` (exit 2, no
traceback, before anything runs)."""
import math

import numpy as np
import pytest

from cosimshaft.analysis.validation import check_units
from cosimshaft.physics.torque_record import TorqueRecord

HEAD = "# a record\n# second comment\n"
OK_ROWS = "0.000,2000,1486\n0.001,2100,1486\n0.002,1900,1486\n"


def write(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def good_record(n=400, dt=5e-4, T=2000.0, rpm=1486.0):
    t = np.arange(n) * dt
    rows = "\n".join(f"{a:.4f},{T + 500 * math.sin(2 * math.pi * 24.77 * a):.3f},{rpm:.3f}" for a in t)
    return rows + "\n"


@pytest.mark.parametrize("kind, text, line, words", [
    # missing columns: the header line, naming what is lacking (and a near miss)
    ("missing T_meas", HEAD + "time [s],torque [N.m]\n0,1\n1,2\n", 3, "required column(s) T_meas"),
    ("missing time", HEAD + "T_meas [N.m],omega_meas [rpm]\n1,2\n3,4\n", 3, "required column(s) time"),
    ("wrong case", HEAD + "Time [s],T_meas\n0,1\n1,2\n", 3, "'Time' for 'time'"),
    ("short row", HEAD + "time,T_meas,omega_meas\n" + OK_ROWS + "0.003,2000\n", 7, "too few columns"),
    # non-monotonic time: the first offending row
    ("time decreases", HEAD + "time,T_meas,omega_meas\n" + OK_ROWS + "0.0015,2000,1486\n", 7,
     "time 0.0015 s is not greater than the previous 0.002 s"),
    ("time repeats", HEAD + "time,T_meas,omega_meas\n0,1,2\n0.001,1,2\n0.001,1,2\n", 6,
     "not greater than the previous"),
    # NaN rows / missing values
    ("nan", HEAD + "time,T_meas,omega_meas\n0,1,2\n0.001,NaN,2\n0.002,1,2\n", 5,
     "cell 'NaN' in column 'T_meas' is not finite"),
    ("empty cell", HEAD + "time,T_meas,omega_meas\n0,1,2\n0.001,,2\n", 5,
     "missing value (empty cell) in column 'T_meas'"),
    ("NA", HEAD + "time,T_meas,omega_meas\n0,1,2\n0.001,1,NA\n", 5, "missing value 'NA' in column 'omega_meas'"),
    ("inf time", HEAD + "time,T_meas\n0,1\ninf,2\n", 5, "cell 'inf' in column 'time' is not finite"),
    # wrong units header
    ("torque unit", HEAD + "time [s],T_meas [lbf.ft]\n0,1\n1,2\n", 3, "unit [lbf.ft] of column 'T_meas'"),
    ("time unit", HEAD + "time [min],T_meas\n0,1\n1,2\n", 3, "unit [min] of column 'time'"),
    ("speed unit", HEAD + "time,T_meas,omega_meas [Hz]\n0,1,2\n1,2,3\n", 3, "unit [Hz] of column 'omega_meas'"),
])
def test_bad_record_one_error_with_file_and_line(tmp_path, kind, text, line, words):
    p = write(tmp_path, text)
    with pytest.raises(ValueError) as exc:
        TorqueRecord.from_csv(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}, line {line}: "), (kind, msg)
    assert words in msg, (kind, msg)
    assert "\n" not in msg


def test_unit_aliases_and_comments(tmp_path):
    # Reference: the unit factors kN·m -> 1000 N·m, r/min -> 2π/60 rad/s; comments kept in order
    p = write(tmp_path, HEAD + "time [ms], T_meas [kN·m], omega_meas [r/min]\n0,2.0,1486\n1,2.5,1490\n",
              "ok.csv")
    rec = TorqueRecord.from_csv(p)
    np.testing.assert_allclose(rec.time, [0.0, 1e-3])
    np.testing.assert_allclose(rec.T_meas, [2000.0, 2500.0])
    np.testing.assert_allclose(rec.omega_meas, np.array([1486, 1490]) * math.pi / 30)
    assert rec.comments == ("a record", "second comment")
    assert rec.header_line == 3 and rec.units["T_meas"] == "kN·m"


@pytest.mark.parametrize("header, scale_T, kwargs, words", [
    # torque written in kN·m but labelled N.m: 1000x too small against the run's mean
    ("time [s],T_meas [N.m],omega_meas [rpm]", 1e-3, {"T_mean_sim": 2040.0}, "mean torque"),
    # speed written in rpm but labelled rad/s: 9.55x the run's speed
    ("time [s],T_meas [N.m],omega_meas [rad/s]", 1.0, {}, "mean speed"),
    # time written in ms but labelled s: 0.5 s per sample, less than 8 samples per revolution
    ("time [s],T_meas [N.m],omega_meas [rpm]", 1.0, {"time_scale": 1e3}, "time column [s]"),
])
def test_implausible_units_header_names_the_header_line(tmp_path, header, scale_T, kwargs, words):
    t = np.arange(400) * 5e-4 * kwargs.pop("time_scale", 1.0)
    T = (2000.0 + 500 * np.sin(2 * math.pi * 24.77 * np.arange(400) * 5e-4)) * scale_T
    rows = "\n".join(f"{a:.6g},{b:.6g},1486" for a, b in zip(t, T))
    p = write(tmp_path, HEAD + header + "\n" + rows + "\n")
    rec = TorqueRecord.from_csv(p)
    with pytest.raises(ValueError) as exc:
        check_units(rec, 1486 * math.pi / 30, **kwargs)
    msg = str(exc.value)
    assert msg.startswith(f"{p}, line 3: "), msg
    assert words in msg and "wrong unit in the header?" in msg, msg


def test_plausible_record_passes_the_units_check(tmp_path):
    # the control of the test above: the same record with correct headers is accepted
    p = write(tmp_path, HEAD + "time [s],T_meas [N.m],omega_meas [rpm]\n" + good_record(), "ok.csv")
    check_units(TorqueRecord.from_csv(p), 1486 * math.pi / 30, T_mean_sim=2040.0)


@pytest.mark.parametrize("text, line", [
    (HEAD + "time [s],T_meas [N.m]\n0,1\n0.001,nan\n", 5),
    (HEAD + "time [s],omega_meas [rpm]\n0,1486\n0.001,1486\n", 3),
    (HEAD + "time [s],T_meas [N.m],omega_meas [rad/s]\n" + good_record(), 3),   # rpm labelled rad/s
])
def test_validate_command_reports_file_and_line_and_exits_2(tmp_path, capsys, text, line):
    """The CLI prints the one error (no traceback) and exits 2 before running anything: the
    FMU folder given does not exist, so a run would fail differently."""
    from cosimshaft.cli import main

    p = write(tmp_path, text)
    rc = main(["validate", "--record", str(p), "--fmus", str(tmp_path / "no_fmus"),
               "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(f"cosimshaft validate: error: {p}, line {line}: "), err
    assert "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()        # nothing started

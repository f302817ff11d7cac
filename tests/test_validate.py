"""Validation against a torque record: the paper's metrics, alignment, the synthetic
sample and its generator, and one end-to-end ``cosimshaft validate`` run."""
import json
import math

import numpy as np
import pytest

from cosimshaft.analysis import validation as va
from cosimshaft.tools import synthetic_record as sr

# a torque with known orders (mean M, amplitudes A_k, phases PH_k) as a function of crank angle
M = 2000.0
A = {1: 300.0, 2: 800.0, 4: 500.0, 6: 120.0}
PH = {1: 0.3, 2: 1.1, 4: -0.7, 6: 2.0}
F_SIM = 24.77                     # Hz, the default machine's running speed


def S(theta):
    return M + sum(a * np.sin(k * theta + PH[k]) for k, a in A.items())


def sim_trace(fs=5000.0, stop=1.0):
    t = np.arange(0.0, stop, 1.0 / fs)
    w = 2 * math.pi * F_SIM
    return va.Trace(t, S(w * t), w, w * t)


def rec_trace(gain, f_rec, delta=0.0, delay=0.0, fs=2000.0, stop=1.0):
    """Record: gain × S at its own speed f_rec, late by ``delay`` [s] and by ``delta`` [rad]
    of its own angle; sampled at fs; angle = ∫omega from 0 at the first sample (Trace)."""
    t = np.arange(0.0, stop, 1.0 / fs)
    w = 2 * math.pi * f_rec
    return va.Trace(t, gain * S(w * (t - delay) - delta), w)


def wrap(x):
    return (x + math.pi) % (2 * math.pi) - math.pi


def test_max_amplitude_error_is_the_papers_definition():
    # Reference: the paper's §5.2 numbers, 3971.81 N·m measured, 3674.22 N·m simulated -> 7.49 %
    # (relative to the record; relative to the simulation it would read 8.10 %).
    pm, ps, err = va.max_amplitude_error([1000.0, -3971.81, 2000.0], [3674.22, 100.0])
    assert (pm, ps) == (3971.81, 3674.22)
    assert round(err, 2) == -7.49
    assert round(abs(err), 2) == va.PAPER["max_amplitude_error_pct"]
    assert va.mean_speed_error(155.0, 155.0 * 1.012) == pytest.approx(1.2)


def test_metrics_on_a_known_signal_angle_alignment():
    """Record = 1.05 × the simulated signal at a speed 1.2 % higher, shifted in angle and
    sampled at 2 kHz (the simulation at 5 kHz). Closed-form answers: amplitude and every
    order's error 1/1.05 − 1; speed error 1/1.012 − 1; RMS error (g − 1)·RMS(S) over the
    record's (g·S) alternating RMS; the angle delay from the construction."""
    g, e, delta = 1.05, 0.012, 0.9
    sim = sim_trace()
    f_rec = F_SIM * (1 + e)
    rec = rec_trace(g, f_rec, delta=delta)
    c = va.compare(sim, rec, "angle", n_rev=10)
    assert c.revolutions == 10
    assert c.max_amplitude_error_pct == pytest.approx(100 * (1 / g - 1), abs=2e-3)
    assert c.mean_speed_error_pct == pytest.approx(100 * (1 / (1 + e) - 1), abs=1e-6)
    ac = math.sqrt(sum(a ** 2 for a in A.values()) / 2)
    rms_closed = (g - 1) * math.sqrt(M ** 2 + ac ** 2)
    assert c.rms_error == pytest.approx(rms_closed, rel=1e-3)
    assert c.rms_error_pct == pytest.approx(100 * rms_closed / (g * ac), rel=1e-3)
    for k in range(0, 13):
        err = c.orders[k]["error_pct"]
        if k == 0 or k in A:
            assert err == pytest.approx(100 * (1 / g - 1), abs=0.02), k
            assert c.orders[k]["meas"] == pytest.approx(g * (M if k == 0 else A[k]), rel=3e-4)
        else:
            assert err is None, k          # the record carries no such order
    # record angle at the window start is put on the simulation's; the rest is the delay
    t0 = c.window[0]
    expected = wrap(delta + 2 * math.pi * F_SIM * t0 - 2 * math.pi * f_rec * t0)
    assert wrap(c.delay - expected) == pytest.approx(0.0, abs=1e-5)
    assert c.correlation > 0.99999


def test_time_alignment_recovers_a_known_delay():
    # Reference: the record built late by 7.1 ms (< half a revolution, 20.2 ms) at the same speed
    sim = sim_trace()
    rec = rec_trace(1.0, F_SIM, delay=0.0071)
    c = va.compare(sim, rec, "time")
    assert c.delay == pytest.approx(0.0071, abs=1e-6)
    assert c.max_amplitude_error_pct == pytest.approx(0.0, abs=1e-3)
    assert c.rms_error < 1e-3 * M
    # a delay is known only modulo a revolution: 7.1 ms + one revolution reads 7.1 ms
    rec2 = rec_trace(1.0, F_SIM, delay=0.0071 + 1 / F_SIM)
    assert va.compare(sim, rec2, "time").delay == pytest.approx(0.0071, abs=1e-6)


def test_speed_offset_drifts_in_time_not_in_angle():
    # Reference: the same signal 1.2 % faster; aligned in angle it overlays exactly, in time
    # it drifts by 0.12 revolution across 10 revolutions (a large RMS error).
    sim = sim_trace()
    rec = rec_trace(1.0, F_SIM * 1.012, delta=0.4)
    by_angle = va.compare(sim, rec, "angle")
    by_time = va.compare(sim, rec, "time")
    assert by_angle.rms_error < 1e-3 * M
    assert by_time.rms_error > 100 * by_angle.rms_error
    # the speed error does not depend on the alignment
    assert by_time.mean_speed_error_pct == pytest.approx(by_angle.mean_speed_error_pct, abs=1e-6)


def test_record_speed_from_torque_periodicity():
    # Reference: the construction's speed, 1.2 % off the guess
    rec = rec_trace(1.0, F_SIM * 1.012, fs=2000.0, stop=0.5)
    w = va.estimate_speed(rec.time, rec.torque, 2 * math.pi * F_SIM)
    assert w == pytest.approx(2 * math.pi * F_SIM * 1.012, rel=1e-7)


def test_order_amplitudes_closed_form():
    # Reference: the construction's amplitudes on whole revolutions, speed varying in time
    t = np.linspace(0.0, 0.5, 4001)
    theta = 2 * math.pi * F_SIM * t + 0.05 * np.sin(2 * math.pi * 3.0 * t)
    o, a, n = va.order_amplitudes(theta, S(theta), max_order=8)
    assert n == 12
    h = va.integer_orders(o, a, 8)
    assert h[0] == pytest.approx(M, rel=1e-6)
    for k in range(1, 9):
        assert h[k] == pytest.approx(A.get(k, 0.0), abs=1e-3 * 800), k


def test_too_short_an_overlap_is_an_error():
    sim = sim_trace()
    rec = va.Trace(np.linspace(0.90, 0.93, 61), np.full(61, 2000.0), 155.6)
    with pytest.raises(va.ValidationError, match="overlap"):
        va.compare(sim, rec)


# ---- the synthetic sample and its generator -------------------------------------------------
def _chain(**over):
    c = dict(sr.CHAIN, pulsation_amplitudes=(0.0, 0.0, 0.0), noise_torque=0.0, noise_rpm=0.0,
             adc_lsb=1e-9, gain=1.0, zero_offset=0.0)
    c.update(over)
    return c


def _amp(t, y, f):
    """Amplitude at f over a whole number of its periods (least squares on cos and sin)."""
    X = np.column_stack([np.cos(2 * math.pi * f * t), np.sin(2 * math.pi * f * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(X, y, rcond=None)
    return math.hypot(c[0], c[1])


def butter_gain(f, fc=400.0):
    return 1.0 / math.sqrt(1.0 + (f / fc) ** 4)     # 2nd-order Butterworth


@pytest.mark.parametrize("f", [100.0, 400.0])
def test_transducer_bandwidth_is_the_documented_butterworth(f):
    # Reference: |H| of a 2nd-order Butterworth, 1/sqrt(1 + (f/fc)^4): -3 dB at 400 Hz
    t = np.arange(0.0, 1.0, 1e-4)
    T = 1000.0 * np.sin(2 * math.pi * f * t)
    tr, Tr, rpm = sr.transducer_chain(t, T, np.full(t.size, 150.0), 150.0 * t, chain=_chain())
    assert np.diff(tr) == pytest.approx(np.full(tr.size - 1, 1 / 2000.0))   # 2 kHz
    assert tr[0] == pytest.approx(sr.CLOCK_START)
    assert _amp(tr, Tr, f) == pytest.approx(1000.0 * butter_gain(f), rel=2e-3)


def test_transducer_pulsation_gain_offset_noise():
    # Reference: the documented settings -- pulsation orders 2/4/6 at 60/40/20 N·m (through the
    # low-pass), gain 1.02, zero offset +25 N·m, noise sigma 12 N·m, seeded
    w = 2 * math.pi * 24.5
    t = np.arange(0.0, 1.5, 1e-4)
    T = np.full(t.size, 2000.0)
    c = dict(sr.CHAIN, adc_lsb=1e-9)
    tr, Tr, rpm = sr.transducer_chain(t, T, np.full(t.size, w), w * t, chain=c)
    f0 = w / (2 * math.pi)
    for k, a in zip(c["pulsation_orders"], c["pulsation_amplitudes"]):
        assert _amp(tr, Tr, k * f0) == pytest.approx(a * butter_gain(k * f0), abs=1.5), k
    assert np.mean(Tr) == pytest.approx(2000.0 * 1.02 + 25.0, abs=1.0)
    assert np.mean(rpm) == pytest.approx(w * 30 / math.pi, abs=0.05)
    # noise: the residual after removing the mean and the pulsation orders
    X = np.column_stack([np.ones_like(tr)] + [f(2 * math.pi * k * f0 * tr) for k in (2, 4, 6)
                                              for f in (np.cos, np.sin)])
    coef, *_ = np.linalg.lstsq(X, Tr, rcond=None)
    assert np.std(Tr - X @ coef) == pytest.approx(12.0, rel=0.05)
    again = sr.transducer_chain(t, T, np.full(t.size, w), w * t, chain=c)
    np.testing.assert_array_equal(again[1], Tr)        # seeded: bit-reproducible


def test_shipped_sample_is_labelled_synthetic_and_matches_the_script():
    from cosimshaft.commands.validate import SAMPLE_RECORD
    from cosimshaft.physics.torque_record import TorqueRecord

    rec = TorqueRecord.from_csv(SAMPLE_RECORD)
    assert rec.comments[0].startswith("SYNTHETIC")
    # the header documents exactly the generator's settings
    assert list(rec.comments) == [h.strip() for h in sr.header_lines()]
    assert np.median(np.diff(rec.time)) == pytest.approx(1 / sr.CHAIN["sample_rate_hz"])
    assert rec.t_first == pytest.approx(sr.CLOCK_START)
    assert rec.duration == pytest.approx(sr.MODEL_STOP - sr.SKIP)
    assert rec.units == {"time": "s", "T_meas": "N.m", "omega_meas": "rpm"}
    # the model's speed differs from the model under test's 1486 rpm: 1470 rpm set
    assert np.mean(rec.omega_meas) * 30 / math.pi == pytest.approx(sr.MODEL_SETTINGS["motor.rpm_set"], abs=0.5)


# ---- end to end ---------------------------------------------------------------------------------
def test_validate_command_on_the_shipped_sample(fmu_dir, tmp_path, capsys):
    from cosimshaft.cli import main
    from cosimshaft.cosim.results import Result

    out = tmp_path / "val"
    rc = main(["validate", "--fmus", str(fmu_dir), "--out", str(out), "--stop-time", "0.4"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "SYNTHETIC" in text
    rep = json.loads((out / "validation.json").read_text())
    assert rep["record_synthetic"] is True and rep["align"] == "angle"
    # the second half of 0.4 s holds 4.95 revolutions, less half a revolution at the end
    assert rep["revolutions"] == 4
    # Reference for the speed error: the generator's 1470 rpm against the scenario's 1486 rpm
    assert rep["mean_speed_error_signed_pct"] == pytest.approx(100 * (1486 / 1470 - 1), abs=0.05)
    assert rep["max_amplitude_error_pct"] == pytest.approx(abs(rep["max_amplitude_error_signed_pct"]))
    # the simulated peak is the largest |T_motor_end| of the run inside the window
    r = Result.from_csv(out / "results.csv")
    w = (r.time >= rep["window_s"][0]) & (r.time <= rep["window_s"][1])
    assert rep["peak_T_sim"] == pytest.approx(np.max(np.abs(r["crank.T_motor_end"][w])), rel=3e-3)
    # the record was played by the TorqueReplay FMU in the loop
    assert "replay.T_meas" in r and np.ptp(r["replay.T_meas"]) > 1000.0
    assert set(rep["orders"]) == {str(k) for k in range(13)}
    assert rep["correlation"] > 0.9
    # the aligned traces: the simulated one is the run's torque on the window's crank angle
    al = np.genfromtxt(out / "validation_aligned.csv", delimiter=",", names=True)
    assert al.size == 4 * 256 and al.dtype.names[0] == "crank_angle_deg"
    assert np.max(np.abs(al["T_sim_Nm"])) == pytest.approx(rep["peak_T_sim"], rel=1e-9)
    assert np.max(np.abs(al["T_meas_Nm"])) == pytest.approx(rep["peak_T_meas"], rel=1e-9)
    for name in ("validation_overlay.png", "validation_spectrum.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000, name
    # the simulated run's own report, with what `cosimshaft report` rebuilds it from
    html = (out / "report.html").read_text()
    assert "Run report" in html and html.count('src="data:image/png;base64,') >= 4
    assert {str(out / n) for n in ("report.html", "summary.json", "scenario.json")} <= set(rep["files"])
    assert main(["report", str(out)]) == 0 and (out / "report.html").read_text() == html

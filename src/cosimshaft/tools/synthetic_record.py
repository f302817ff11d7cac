"""The shipped SYNTHETIC torque record: what it is made of, and how to make it again.

We have no field record of the paper's compressor. To exercise ``cosimshaft validate``
on something that is *not* the model under test, this script builds a stand-in:

1. **A different model.** The monolithic reference (:func:`cosimshaft.reference.
   run_monolithic`: one ODE, fixed-step RK4 at 10 µs, not the FMUs) of the default
   machine at other settings (``MODEL_SETTINGS``): crosshead-pin clearance 0.12 mm instead
   of 0.10 mm, discharge pressure 2.6 MPa instead of 2.5 MPa, motor speed 1470 rpm
   instead of 1486 rpm. Its motor-end coupling torque and coupling-side journal speed
   are recorded every 0.1 ms over ``MODEL_STOP`` = 1.5 s; the first ``SKIP`` = 0.5 s
   (the start transient) are dropped, as the paper dropped "unstable data".
2. **A transducer chain** (``CHAIN``), in this order:

   * strain-gauge bridge calibration: gain 1.02 (2 % sensitivity error) and a zero
     offset of +25 N·m;
   * pipeline-pulsation torque: harmonics at orders 2, 4 and 6 of the record's own
     running speed, 60, 40 and 20 N·m, phases 0.4, 1.9, −0.8 rad from throw 1's crank
     angle (the paper names "pipeline airflow pulsation" as an error source);
   * telemetry bandwidth: a causal 2nd-order Butterworth low-pass at 400 Hz on torque
     and speed (it lags the 24.5 Hz fundamental by 5°);
   * sampling: 2 kHz (every 5th model sample; the co-simulation records at 5 kHz);
   * white measurement noise: σ = 12 N·m on torque, σ = 0.3 rpm on speed, seeded
     (``SEED``), so every run of this script writes the same file;
   * ADC resolution: torque rounded to 0.305 N·m (16 bit over ±10 kN·m), speed to
     0.001 rpm;
   * clock: record time = model time − 0.5 s + ``CLOCK_START`` (7.3125 s): the
     acquisition clock does not share the simulation's origin.

The header of the CSV repeats all of this in comment lines and names the file SYNTHETIC.

    python -m cosimshaft.tools.synthetic_record [--out FILE.csv]

(default: the shipped ``cosimshaft/data/records/synthetic_torque_record.csv``). The model
is chaotic with pin clearance (see README, monolithic reference), so another compiler or
CPU may move the last digits of the torque; the transducer chain and the noise are
bit-reproducible.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.signal import butter, lfilter, lfilter_zi

OUT_DEFAULT = Path(__file__).resolve().parents[1] / "data" / "records" / "synthetic_torque_record.csv"
SEED = 20260512
MODEL_SCENARIO = "default"
MODEL_STOP = 1.5          # s
MODEL_INTERVAL = 1e-4     # s, model record interval (10 kHz)
SKIP = 0.5                # s, start transient dropped
CLOCK_START = 7.3125      # s, record clock at the first kept sample
#: parameters differing from the model under test (the default scenario)
MODEL_SETTINGS = {
    **{f"crank.clearance_{i}": 0.12e-3 for i in range(1, 5)},   # m (default 0.10e-3)
    **{f"gas.Pd_{i}": 2.6e6 for i in range(1, 5)},              # Pa (default 2.5e6)
    "motor.rpm_set": 1470.0,                                    # rpm (default 1486)
}
CHAIN = {
    "gain": 1.02,                    # bridge sensitivity error
    "zero_offset": 25.0,             # N·m
    "pulsation_orders": (2, 4, 6),
    "pulsation_amplitudes": (60.0, 40.0, 20.0),   # N·m
    "pulsation_phases": (0.4, 1.9, -0.8),         # rad, from throw 1's crank angle
    "lowpass_hz": 400.0,             # 2nd-order Butterworth, causal
    "lowpass_order": 2,
    "sample_rate_hz": 2000.0,
    "noise_torque": 12.0,            # N·m, σ
    "noise_rpm": 0.3,                # rpm, σ
    "adc_lsb": 20e3 / 2 ** 16,       # N·m (16 bit over ±10 kN·m)
}


def run_model(stop: float = MODEL_STOP):
    """The monolithic reference at ``MODEL_SETTINGS``: (time [s], T_motor_end [N·m],
    omega [rad/s], theta_1 [rad]) every ``MODEL_INTERVAL``."""
    from cosimshaft.cosim.scenarios import load_system
    from cosimshaft.reference import run_monolithic

    s = load_system(MODEL_SCENARIO)
    s.experiment.stop_time = stop
    s.experiment.record_interval = MODEL_INTERVAL
    for k, v in MODEL_SETTINGS.items():
        s.set(k, v)
    r = run_monolithic(s)
    return r.time.copy(), r["crank.T_motor_end"].copy(), r["crank.omegaj_1"].copy(), \
        np.unwrap(r["crank.theta_1"])


def transducer_chain(t, T, omega, theta, chain: dict = CHAIN, seed: int = SEED,
                     skip: float = SKIP, clock_start: float = CLOCK_START):
    """Turn model outputs (uniform ``t`` [s]) into what a telemetry strain gauge would
    record: returns (record time [s], torque [N·m], speed [rpm]). Steps in the module
    docstring, in that order."""
    t = np.asarray(t, dtype=float)
    dt = float(t[1] - t[0])
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0):
        raise ValueError("the model output must be sampled uniformly")
    y = chain["gain"] * np.asarray(T, dtype=float) + chain["zero_offset"]
    for k, a, ph in zip(chain["pulsation_orders"], chain["pulsation_amplitudes"], chain["pulsation_phases"]):
        y = y + a * np.cos(k * np.asarray(theta, dtype=float) + ph)
    b, a_ = butter(chain["lowpass_order"], chain["lowpass_hz"], fs=1.0 / dt)
    # start the filter in steady state at the first value: no step transient at t = 0
    zi = lfilter_zi(b, a_)
    y, _ = lfilter(b, a_, y, zi=zi * y[0])
    w, _ = lfilter(b, a_, omega, zi=zi * omega[0])
    step = int(round(1.0 / (chain["sample_rate_hz"] * dt)))
    if abs(step * dt * chain["sample_rate_hz"] - 1.0) > 1e-9:
        raise ValueError(f"sample rate {chain['sample_rate_hz']} Hz is not a divisor of the model rate {1 / dt:g} Hz")
    keep = np.flatnonzero(t >= skip - 1e-12)[::step]
    rng = np.random.default_rng(seed)
    Ts = y[keep] + rng.normal(0.0, chain["noise_torque"], keep.size)
    rpm = w[keep] * 30.0 / math.pi + rng.normal(0.0, chain["noise_rpm"], keep.size)
    Ts = np.round(Ts / chain["adc_lsb"]) * chain["adc_lsb"]
    return t[keep] - skip + clock_start, Ts, np.round(rpm, 3)


def header_lines() -> list[str]:
    c = CHAIN
    pul = ", ".join(f"{k}x {a:g} N.m at {p:+g} rad" for k, a, p in
                    zip(c["pulsation_orders"], c["pulsation_amplitudes"], c["pulsation_phases"]))
    return [
        "SYNTHETIC torque record -- produced by a model, NOT a measurement.",
        "Made by: python -m cosimshaft.tools.synthetic_record (cosimshaft/tools/synthetic_record.py)",
        f"Model: monolithic reference (run_monolithic, RK4 10 us) of scenario '{MODEL_SCENARIO}' with",
        "  crosshead-pin clearance 0.12 mm (model under test: 0.10 mm), discharge pressure",
        "  2.6 MPa (2.5 MPa), motor speed 1470 rpm (1486 rpm);",
        f"  {MODEL_STOP:g} s at {MODEL_INTERVAL * 1e3:g} ms, first {SKIP:g} s dropped (start transient).",
        "Signals: T_meas = the model's motor-end coupling torque crank.T_motor_end;",
        "  omega_meas = its coupling-side journal speed crank.omegaj_1.",
        "Transducer chain (in this order):",
        f"  bridge calibration gain {c['gain']:g}, zero offset {c['zero_offset']:+g} N.m;",
        f"  pipeline-pulsation torque {pul} (orders of the record's running speed);",
        f"  {c['lowpass_order']}nd-order Butterworth low-pass {c['lowpass_hz']:g} Hz (causal) on torque and speed;",
        f"  sampled at {c['sample_rate_hz']:g} Hz; white noise sigma {c['noise_torque']:g} N.m and "
        f"{c['noise_rpm']:g} rpm (seed {SEED});",
        f"  torque rounded to {c['adc_lsb']:.4g} N.m (16 bit over +-10 kN.m), speed to 0.001 rpm;",
        f"  record clock = model time - {SKIP:g} s + {CLOCK_START:g} s.",
    ]


def write_record(path, time, T, rpm) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [f"# {h}" for h in header_lines()]
    rows.append("time [s], T_meas [N.m], omega_meas [rpm]")
    rows += [f"{a:.4f}, {b:.2f}, {c:.3f}" for a, b, c in zip(time, T, rpm)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cosimshaft.tools.synthetic_record",
                                 description="Write the SYNTHETIC torque record (see the module docstring).")
    ap.add_argument("--out", default=str(OUT_DEFAULT), help="CSV to write (default: the shipped sample)")
    a = ap.parse_args(argv)
    t, T, w, th = run_model()
    path = write_record(a.out, *transducer_chain(t, T, w, th))
    print(f"wrote {path} (SYNTHETIC)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Fillet stress estimate against hand-computed section stresses."""
import math

import numpy as np
import pytest

from cosimshaft.analysis import stress
from cosimshaft.cosim.results import Result
from cosimshaft.physics.crank_train import CrankTrainParams


def test_shaft_stresses_hand_computed():
    # d = 89 mm journal, T = 3.58 kN·m, M = 650 N·m, Kt = 1.8, Kb = 2.6
    d, T, M = 0.089, 3579.03, 650.0
    tau0 = 16 * T / (math.pi * d ** 3)           # 25.88 MPa by hand
    sig0 = 32 * M / (math.pi * d ** 3)           # 9.40 MPa by hand
    assert tau0 == pytest.approx(25.88e6, rel=1e-3) and sig0 == pytest.approx(9.40e6, rel=1e-3)
    tau, sig, eq = stress.shaft_stresses(T, M, d, kt_torsion=1.8, kt_bending=2.6)
    assert float(tau) == pytest.approx(1.8 * tau0, rel=1e-12)
    assert float(sig) == pytest.approx(2.6 * sig0, rel=1e-12)
    assert float(eq) == pytest.approx(math.sqrt((2.6 * sig0) ** 2 + 3 * (1.8 * tau0) ** 2), rel=1e-12)
    with pytest.raises(ValueError, match="diameter"):
        stress.shaft_stresses(T, M, 0.0)


def test_default_fillet_geometry_is_the_fe_crankshaft():
    g = stress.FilletGeometry.default()
    assert (g.d_journal, g.L_journal, g.d_pin, g.L_pin) == (0.089, 0.060, 0.095, 0.090)
    assert g.pitch == pytest.approx(0.230)
    assert g.z_pin_fillet == pytest.approx(0.070) and g.z_journal_fillet == pytest.approx(0.030)


def _record(cols, t):
    names = list(cols)
    r = Result("synthetic", names, [""] * len(names), len(t))
    for k in range(len(t)):
        r.record(t[k], np.array([cols[n][k] for n in names]))
    return r


def test_stress_analysis_on_known_section_forces():
    p = CrankTrainParams()
    t = np.linspace(0, 0.1, 101)
    T0, F1 = 3000.0, 40e3
    cols = {"crank.T_crank_end": np.full_like(t, T0)}
    # throw angles with a constant twist between throws 1 and 2 of T12/k: section torque T12
    T12 = 1800.0
    off = np.radians(np.array(p.crank_phase_deg) - np.array(p.cylinder_angle_deg))
    tw = [T12 / p.k_crank[0], 0.0, 0.0]
    phi0 = 155.6 * t
    for i in range(4):
        cols[f"crank.theta_{i + 1}"] = phi0 - sum(tw[:i]) + off[i]
        cols[f"crank.omegaj_{i + 1}"] = np.full_like(t, 155.6)
        cols[f"crank.F_contact_{i + 1}"] = np.full_like(t, F1 if i == 0 else 0.0)
    out = stress.stress_analysis(_record(cols, t), p)
    g = stress.FilletGeometry.default()
    d3 = math.pi * g.d_journal ** 3
    # journal 1: T0 and the bearing reaction F1/2 at the fillet z = L_j/2
    tau = 1.8 * 16 * T0 / d3
    sig = 2.6 * 32 * (F1 / 2 * 0.030) / d3
    assert out["fillets"]["journal_1"]["peak_eq"] == pytest.approx(math.sqrt(sig ** 2 + 3 * tau ** 2), rel=1e-6)
    # journal 2 (between throws 1 and 2): the reconstructed section torque T12, same reaction
    tau2 = 1.8 * 16 * T12 / d3
    assert out["fillets"]["journal_2"]["peak_tau"] == pytest.approx(tau2, rel=1e-6)
    assert out["fillets"]["journal_2"]["peak_sigma"] == pytest.approx(sig, rel=1e-9)
    # pin 1: torque entering throw 1 (T0), moment F1/2 at z = pitch/2 − L_pin/2 = 70 mm
    dp3 = math.pi * g.d_pin ** 3
    eq_pin = math.sqrt((2.6 * 32 * F1 / 2 * 0.070 / dp3) ** 2 + 3 * (1.8 * 16 * T0 / dp3) ** 2)
    assert out["fillets"]["pin_1"]["peak_eq"] == pytest.approx(eq_pin, rel=1e-6)
    assert out["peak_stress"] == max(f["peak_eq"] for f in out["fillets"].values())
    # journal 3 carries no torque (no twist) and no bending (throws 2, 3 unloaded)
    assert out["fillets"]["journal_3"]["peak_eq"] == pytest.approx(0.0, abs=1e-3)


def test_stress_analysis_missing_outputs_gives_zero_with_reason():
    t = np.linspace(0, 0.1, 11)
    out = stress.stress_analysis(_record({"crank.T_crank_end": 0 * t}, t), CrankTrainParams())
    assert out["peak_stress"] == 0.0 and "crank.theta_1" in out["reason"]


def test_fe_stress_is_the_bodys_own_fillet_outputs():
    """shaft_model fe with the FE body's fillet outputs recorded: each fillet's peak σ_eq =
    √(σ² + 3τ²) of its recorded σ and τ over the window (hand-computed), the run's peak the
    largest of them; without those outputs the estimate (source "estimate")."""
    t = np.linspace(0.0, 0.1, 11)
    cols = {"crank.T_crank_end": np.full(11, 2000.0)}
    for i in range(1, 5):
        cols[f"crank.theta_{i}"] = 155.0 * t
        cols[f"crank.omegaj_{i}"] = np.full(11, 155.0)
        cols[f"crank.F_contact_{i}"] = np.full(11, 1e4)
    for j in range(1, 6):
        cols[f"crank.sigma_jf_{j}"] = 1e6 * j * np.sin(10 * t) ** 2
        cols[f"crank.tau_jf_{j}"] = np.full(11, 2e6)
    for k in range(1, 5):
        cols[f"crank.sigma_pf_{k}"] = np.full(11, 3e6 * k)
        cols[f"crank.tau_pf_{k}"] = -1e6 * t * 10
    p = CrankTrainParams(shaft_model="fe")
    mask = t >= 0.05
    st = stress.stress_analysis(_record(cols, t), p, mask)
    assert st["source"] == "FE body"
    s5 = 5e6 * np.sin(10 * t[mask]) ** 2
    assert st["fillets"]["journal_5"]["peak_eq"] == pytest.approx(np.max(np.sqrt(s5 ** 2 + 3 * 2e6 ** 2)), rel=1e-12)
    want_pin4 = math.sqrt(12e6 ** 2 + 3 * 1e6 ** 2)         # τ peaks at t = 0.1 s, σ constant
    assert st["fillets"]["pin_4"]["peak_eq"] == pytest.approx(want_pin4, rel=1e-12)
    assert st["fillets"]["pin_4"]["peak_tau"] == pytest.approx(1e6, rel=1e-12)
    assert st["peak_stress"] == pytest.approx(want_pin4, rel=1e-12) and st["fillet_of_peak"] == "pin_4"
    lumped = stress.stress_analysis(_record(cols, t), CrankTrainParams(), mask)
    assert lumped["source"] == "estimate" and lumped["peak_stress"] != st["peak_stress"]


def test_fe_fatigue_damage_per_hour_is_miners_sum_of_the_fillets_cycles():
    """An FE-body fillet cycling fully reversed above the endurance limit: its damage per
    hour is n/N (n the window's cycles, N the material's cycles at that amplitude) scaled
    to an hour; fillets below the limit do no damage, and the worst fillet is named."""
    from cosimshaft.physics import fatigue

    m = fatigue.ShaftSteel()
    amp = 1.5 * m.S_e
    n_cyc, span = 20, 0.2
    t = np.linspace(0.0, span, 4 * n_cyc + 1)               # from peak to peak: n full cycles
    cols = {}
    for j in range(1, 6):
        cols[f"crank.sigma_jf_{j}"] = (amp if j == 3 else 0.5 * m.S_e) * np.cos(2 * np.pi * n_cyc * t / span)
        cols[f"crank.tau_jf_{j}"] = np.zeros_like(t)
    for k in range(1, 5):
        cols[f"crank.sigma_pf_{k}"] = np.zeros_like(t)
        cols[f"crank.tau_pf_{k}"] = np.zeros_like(t)
    st = stress.stress_analysis(_record(cols, t), CrankTrainParams(shaft_model="fe"))
    want = n_cyc / m.cycles_to_failure(amp) * 3600.0 / span
    assert st["fillets"]["journal_3"]["damage_per_hour"] == pytest.approx(want, rel=1e-9)
    assert st["fillets"]["journal_1"]["damage_per_hour"] == 0.0
    assert st["fatigue"]["fillet"] == "journal_3"
    assert st["fatigue"]["hours_to_initiation"] == pytest.approx(1.0 / want, rel=1e-9)

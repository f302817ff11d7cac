"""Crosshead-pin contact laws and friction (paper eqs. 2–5, 11–12).

References: an independent re-implementation of Ambrósio's continuous modified-Coulomb
law written here from its published piecewise form; the Lankarani–Nikravesh model's
defining property (a central impact of a free mass rebounds with the chosen
coefficient of restitution, for e close to 1), integrated with scipy's solve_ivp; the
hand values of the stiffness formulas.
"""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosimshaft.physics import pin_contact as pc

E_EFF = pc.effective_modulus(2.07e11, 0.29, 1.10e11, 0.34)
KW = dict(K_ln=pc.ln_stiffness(0.035, 1e-4, E_EFF), restitution=0.9, clearance=1e-4, E_eff=E_EFF,
          length=0.08, C_max=1e5, h_max=1e-5)


def test_effective_modulus_and_stiffness_hand_values():
    E = 1.0 / ((1 - 0.29 ** 2) / 2.07e11 + (1 - 0.34 ** 2) / 1.10e11)
    assert E_EFF == pytest.approx(E, rel=1e-15)
    # Flores form: 4/(3(σp+σb))·sqrt(Rp·Rb/(Rb−Rp)) with Rb = Rp + c
    assert KW["K_ln"] == pytest.approx(4 / 3 * E * math.sqrt(0.035 * 0.0351 / 1e-4), rel=1e-14)
    # improved EFM at h = c: (π/8)·E·L·sqrt(2c·25c²/(8c³)) = (π/8)·E·L·sqrt(50/8)
    assert float(pc.efm_stiffness(1e-4, 1e-4, E, 0.08)) == pytest.approx(math.pi / 8 * E * 0.08 * math.sqrt(6.25),
                                                                          rel=1e-14)


@pytest.mark.parametrize("model", [0, 1, 2])
def test_contact_force_is_continuous_at_zero_penetration(model):
    for hdot in (-0.5, 0.0, 0.5):
        f_minus = pc.normal_force(model, -1e-12, hdot, 0.3, **KW)
        f_zero = pc.normal_force(model, 0.0, hdot, 0.3, **KW)
        f_plus = pc.normal_force(model, 1e-12, hdot, 0.3, **KW)
        assert f_minus == 0.0 and f_zero == 0.0
        assert 0.0 <= f_plus < 1e-3           # no jump at first contact
    # and grows with penetration
    assert pc.normal_force(model, 1e-5, 0.0, 0.3, **KW) > pc.normal_force(model, 5e-6, 0.0, 0.3, **KW) > 0


def ambrosio(v, mu_s, mu_d, v_s, v_d):
    """Independent scalar implementation of the continuous modified Coulomb law."""
    if abs(v) > v_d:
        return -mu_d * math.copysign(1.0, v)
    if abs(v) >= v_s:
        u = (abs(v) - v_d) / (v_s - v_d)
        return -(mu_d + (mu_s - mu_d) * u ** 2 * (3 - 2 * u)) * math.copysign(1.0, v)
    w = (v + v_s) / (2 * v_s)
    return mu_s - 2 * mu_s * w ** 2 * (3 - 2 * w)


def test_friction_law_point_by_point_and_continuous():
    ms, md, vs, vd = 0.10, 0.08, 1e-3, 1e-2
    v = np.concatenate([np.linspace(-0.05, 0.05, 2001), [vs, -vs, vd, -vd, 0.0]])
    got = pc.friction_coefficient(v, ms, md, vs, vd)
    want = np.array([ambrosio(x, ms, md, vs, vd) for x in v])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    assert pc.friction_coefficient(0.0, ms, md, vs, vd) == pytest.approx(0.0, abs=1e-15)
    assert pc.friction_coefficient(vs, ms, md, vs, vd) == pytest.approx(-ms)       # stiction peak
    assert pc.friction_coefficient(-vd, ms, md, vs, vd) == pytest.approx(md)      # full dynamic
    # continuous: no jump anywhere (finest grid step 5e-5 m/s)
    fine = np.linspace(-0.02, 0.02, 400001)
    assert np.max(np.abs(np.diff(pc.friction_coefficient(fine, ms, md, vs, vd)))) < 1e-3
    # opposes sliding
    assert np.all(pc.friction_coefficient(v[v > vs], ms, md, vs, vd) < 0)


# LN is derived for e close to 1; at e = 0.8 it rebounds at 0.847 (measured), the known
# under-damping of the model for low e, so the check covers its range of validity.
@pytest.mark.parametrize("e_r", [0.98, 0.95, 0.9])
def test_ln_free_pin_rebounds_with_the_restitution_coefficient(e_r):
    """A 4 kg pin hits the bushing at 0.5 m/s; LN's hysteresis damping gives back e·v."""
    m, v_in = 4.0, 0.5
    kw = dict(KW, restitution=e_r)

    def rhs(t, s):
        h, hd = s
        return [hd, -pc.normal_force(0, h, hd, v_in, **kw) / m]

    out = lambda t, s: s[0] + 1e-12 if t > 0 else 1.0
    out.terminal, out.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 0.01), [0.0, v_in], events=out, rtol=1e-10, atol=1e-14, max_step=1e-6)
    v_out = -sol.y_events[0][0][1]
    tol = {0.98: 0.005, 0.95: 0.01, 0.9: 0.02}[e_r]
    assert v_out / v_in == pytest.approx(e_r, rel=tol)

"""The films reach the torsion as the linearised spinning body predicts: the crank-end
torque orders of two co-simulations of the fe crank train — rigid journals against the
linear oil films (their rub contact moved out of reach) — against the frequency-domain
forced response of the same body (physics.body_modal, Hill's method for the films'
anisotropy) under each run's own rod forces. The reciprocating masses are set to 0, where
the linearisation holds (constant inertia); with them the amplitudes near the second
torsional mode are off by up to 2× while the films' change per order still holds within
7 % (README: measured)."""
import numpy as np
import pytest

from cosimshaft.analysis import forced_response as fr
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system
from cosimshaft.physics import body_modal as bm
from cosimshaft.physics import modal

CASES = {"rigid": ("ideal", "rigid"), "films": ("sbc-linear", "SBC")}


def system(name):
    s = load_system(name)
    s.set("crank.shaft_model", "fe")
    for i in range(1, 5):
        s.set(f"crank.m_rec_{i}", 0.0)
        s.set(f"crank.c_bearing_{i}", 1.0)          # m: no rub (the film stays linear)
    return s


@pytest.fixture(scope="module")
def orders(fmu_dir):
    out = {}
    for key, (name, case) in CASES.items():
        s = system(name)
        spec, rpm = modal.spec_from_system(s)
        r = Master(s, fmu_dir, progress=False).run()
        out[key] = fr.predicted_crank_end_orders(r, "crank", "gas", bm.BodyTrainBuilder(spec), case, rpm)
    return out


def _significant(o):
    amp = np.abs(o["simulated"])
    return amp >= 0.01 * amp.max()


def test_forced_response_predicts_each_torque_order_of_the_rigid_journal_run(orders):
    """Orders 1–12 of at least 1 % of the largest: within 5 % (measured ≤ 4.2 %, at 2×)."""
    o = orders["rigid"]
    sel = _significant(o)
    assert sel.sum() >= 8
    np.testing.assert_allclose(np.abs(o["predicted"][sel]), np.abs(o["simulated"][sel]), rtol=0.05)


def test_the_films_change_of_each_order_is_the_forced_responses(orders):
    """|T_k| on films over |T_k| on rigid journals, co-simulated against predicted, per
    order within 5 % (measured ≤ 0.7 %); the films do change the torsion (7×: −15 %)."""
    rig, film = orders["rigid"], orders["films"]
    sel = _significant(rig) & _significant(film)
    sim = np.abs(film["simulated"][sel]) / np.abs(rig["simulated"][sel])
    pred = np.abs(film["predicted"][sel]) / np.abs(rig["predicted"][sel])
    assert np.abs(sim - 1).max() > 0.10
    np.testing.assert_allclose(sim, pred, rtol=0.05)

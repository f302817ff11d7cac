"""The films reach the torsion as the linearised train predicts: the crank-end torque
orders of co-simulations — rigid journals against linear oil films (their rub contact
moved out of reach), on the spinning FE body and on the lumped chain — against the
frequency-domain forced response of the same crank train linearised along its rigid
rotation (physics.crank_train.periodic: Hill's method on the stepper's own Jacobian, the
reciprocating masses' variable inertia and the films' anisotropy kept), under each run's
gas forces as functions of the crank angle. A mean-inertia linearisation misses the fe
orders 6× and 7× by up to 2× (README: measured); this one does not."""
import numpy as np
import pytest

from cosimshaft.analysis import forced_response as fr
from cosimshaft.cosim.master import Master
from cosimshaft.cosim.scenarios import load_system

RUNS = {"rigid": "ideal", "films": "sbc-linear"}


def system(name, shaft_model):
    s = load_system(name)
    s.set("crank.shaft_model", shaft_model)
    for i in range(1, 5):
        s.set(f"crank.c_bearing_{i}", 1.0)          # m: no rub (the film stays linear)
    return s


@pytest.fixture(scope="module", params=["fe", "lumped"])
def orders(request, fmu_dir):
    out = {}
    for key, name in RUNS.items():
        s = system(name, request.param)
        r = Master(s, fmu_dir, progress=False).run()
        out[key] = fr.predicted_crank_end_orders(r, s)
    return request.param, out


def _significant(o):
    return o["simulated"] >= 0.02 * o["simulated"].max()


def test_forced_response_predicts_each_torque_order(orders):
    """Orders 1–12 above 2 % of the largest, rigid journals and films: within 5 %
    (measured on fe ≤ 1.8 %, 11× 3.9 %)."""
    model, runs = orders
    for key, o in runs.items():
        sel = _significant(o)
        assert sel.sum() >= 8, (model, key)
        np.testing.assert_allclose(o["predicted"][sel], o["simulated"][sel], rtol=0.05, err_msg=f"{model} {key}")


def test_the_films_change_of_each_order_is_the_forced_responses(orders):
    """|T_k| on films over |T_k| on rigid journals, co-simulated against predicted, per
    order within 5 %; on the fe body the films change the torsion (6×: +20 %)."""
    model, runs = orders
    rig, film = runs["rigid"], runs["films"]
    sel = _significant(rig) & _significant(film)
    sim = film["simulated"][sel] / rig["simulated"][sel]
    pred = film["predicted"][sel] / rig["predicted"][sel]
    if model == "fe":
        assert np.abs(sim - 1).max() > 0.10
    np.testing.assert_allclose(sim, pred, rtol=0.05)

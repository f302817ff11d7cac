"""FE-recovered fillet stresses against closed forms, statics and the estimate."""
import numpy as np
import pytest

from cosimshaft.analysis import shaft_stress as ss, stress
from cosimshaft.physics import crankshaft_fe as fe


def _mid_sections(model, node):
    """Sections just left and right of ``node`` (ends of its two elements)."""
    left = next(i for i, e in enumerate(model.elements) if e.n2 == node)
    right = next(i for i, e in enumerate(model.elements) if e.n1 == node)
    L = np.linalg.norm(model.x[1] - model.x[0])
    return [ss.Section("left", left, L, 0.05, "s"), ss.Section("right", right, 0.0, 0.05, "s")]


def test_simply_supported_point_load_gives_FL_over_4():
    L, F, n_el = 1.2, 7.5e3, 12
    m = fe.straight_shaft(L, 0.05, n_el)
    held = [m.dof(0, "ux"), m.dof(0, "uy"), m.dof(0, "uz"), m.dof(0, "rz"), m.dof(n_el, "ux"), m.dof(n_el, "uy")]
    f = np.zeros(m.ndof)
    f[m.dof(n_el // 2, "ux")] = F
    secs = _mid_sections(m, n_el // 2)
    out = ss.fillet_stresses(m, f, ss.Supports(tuple(held)), secs, relief=False)
    for s in out["sections"].values():
        assert s["M"] == pytest.approx(F * L / 4, rel=1e-6)
        assert abs(s["T"]) < 1e-9 * F * L


def test_pure_end_torque_is_carried_everywhere():
    L, T, n_el = 1.0, 2.0e3, 10
    m = fe.straight_shaft(L, 0.05, n_el)
    held = [m.dof(0, c) for c in ("ux", "uy", "uz", "rz")] + [m.dof(n_el, "ux"), m.dof(n_el, "uy")]
    f = np.zeros(m.ndof)
    f[m.dof(n_el, "rz")] = T
    secs = [ss.Section(f"e{i}", i, 0.5 * L / n_el, 0.05, "s") for i in range(n_el)]
    out = ss.fillet_stresses(m, f, ss.Supports(tuple(held)), secs, relief=False)
    for s in out["sections"].values():
        assert abs(s["T"]) == pytest.approx(T, rel=1e-9)
        assert s["M"] < 1e-9 * T


def _rigid_modes(x):
    G = np.zeros((6 * len(x), 6))
    for a in range(3):
        G[a::6, a] = 1.0
    for a in range(3):           # rotation about axis a: u = e_a × x, θ = e_a
        e = np.zeros(3)
        e[a] = 1.0
        G[0::6, 3 + a], G[1::6, 3 + a], G[2::6, 3 + a] = np.cross(e, x).T
        G[3 + a::6, 3 + a] = 1.0
    return G


@pytest.mark.parametrize("film", [False, True])
def test_crankshaft_reactions_balance_the_loads(film):
    m = fe.CrankshaftGeometry.default().build()
    rng = np.random.default_rng(3)
    loads = ss.Loads(3.5e3, rng.normal(0, 40e3, (4, 2)))
    springs = {f"journal_{j}": np.array([[2e9, 3e8], [-1e8, 5e9]]) for j in (2, 4)} if film else None
    sup = ss.crankshaft_supports(m, springs)
    out = ss.fillet_stresses(m, loads, sup)
    f_eff = out["f"] - out["alpha"] * (m.M @ fe.rigid_rotation_z(m.x))
    G = _rigid_modes(m.x)
    scale = np.max(np.abs(G.T @ out["f"]))
    assert np.max(np.abs(G.T @ (f_eff + out["reactions"]))) < 1e-9 * scale
    # reactions only at supports; the held rz at the coupling takes ≈ nothing (inertia relief)
    r = out["reactions"].copy()
    sup_dofs = list(sup.held) + [m.dof(n, c) for n in sup.springs for c in ("ux", "uy")]
    r[sup_dofs] = 0.0
    assert np.max(np.abs(r)) < 1e-9 * scale
    assert abs(out["reactions"][m.dof("coupling", "rz")]) < 1e-9 * scale
    if film:   # the spring reactions are −K·u at those journals
        n = m.nodes["journal_2"]
        u = out["u"][[m.dof(n, "ux"), m.dof(n, "uy")]]
        np.testing.assert_allclose(out["reactions"][[m.dof(n, "ux"), m.dof(n, "uy")]],
                                   -springs["journal_2"] @ u, rtol=1e-6, atol=1e-9 * scale)


def test_short_cpc_run_fe_recovery_is_of_the_estimates_order(fmu_dir):
    from cosimshaft.analysis import case
    from cosimshaft.cosim.master import Master
    from cosimshaft.cosim.scenarios import load_system

    s = load_system("cpc")
    s.experiment.stop_time = 0.3
    r = Master(s, fmu_dir, progress=False).run()
    p = case.crank_params(s)
    mask = r.time >= 0.1
    fe_ = ss.shaft_stress_analysis(r, p, mask)
    est = stress.stress_analysis(r, p, mask)
    print(f"\ncpc 0.3 s: FE recovery {fe_['peak_stress'] / 1e6:.1f} MPa at {fe_['fillet_of_peak']}, "
          f"estimate {est['peak_stress'] / 1e6:.1f} MPa at {est['fillet_of_peak']}")
    assert np.isfinite(fe_["peak_stress"]) and fe_["peak_stress"] > 0
    assert 0.3 < fe_["peak_stress"] / est["peak_stress"] < 3.0
    assert fe_["n_instants"] <= ss.MAX_INSTANTS
    assert set(fe_["fillets"]) == set(est["fillets"])

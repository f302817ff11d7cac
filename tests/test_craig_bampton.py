"""Craig–Bampton reduction of the default crankshaft against the full FE model, and the
reduced interfaces offered to the crank train."""
import numpy as np
import pytest
import scipy.linalg as sl

from cosimshaft.physics import craig_bampton as cbm, crankshaft_fe as fe
from cosimshaft.physics.crank_train import CrankTrainParams


@pytest.fixture(scope="module")
def model():
    return fe.CrankshaftGeometry.default().build()


def hz(K, M):
    return np.sqrt(np.clip(sl.eigh(K, M, eigvals_only=True), 0, None)) / (2 * np.pi)


def test_reduced_free_free_within_one_percent(model):
    full = hz(model.K, model.M)[6:16]
    rs = cbm.reduced_crankshaft(model=model, n_modes=24)
    red = hz(rs.K, rs.M)[6:16]
    err = red / full - 1
    assert np.all(err > -1e-9)                  # a Ritz reduction never underestimates
    assert np.max(err) < 0.01, err
    assert rs.M.shape == (6 * 10 + 24,) * 2
    assert rs.dofs[:6] == [f"coupling.{d}" for d in fe.DOF_NAMES] and rs.dofs[-1] == "mode_24"


def test_more_modes_converge(model):
    full = hz(model.K, model.M)[6:16]
    errs = [np.max(hz(r.K, r.M)[6:16] / full - 1)
            for r in (cbm.reduced_crankshaft(model=model, n_modes=n) for n in (0, 6, 24))]
    assert errs[0] > errs[1] > errs[2]
    assert errs[0] > 0.01                       # Guyan alone is not good enough


def test_supported_shaft_matches_full(model):
    """Rigid supports at the journals (boundary DOFs): reduction vs full model."""
    held = [model.dof(j, d) for j in model.nodes if j.startswith("journal_") for d in ("ux", "uy")]
    held.append(model.dof("journal_1", "uz"))
    keep = np.setdiff1d(np.arange(model.ndof), held)
    full = hz(model.K[np.ix_(keep, keep)], model.M[np.ix_(keep, keep)])[1:11]   # [0]: free rotation
    rs = cbm.reduced_crankshaft(model=model, n_modes=24)
    hold = [rs.index(f"{j}.{d}") for j in rs.positions if j.startswith("journal_") for d in ("ux", "uy")]
    hold.append(rs.index("journal_1.uz"))
    kr = np.setdiff1d(np.arange(len(rs.dofs)), hold)
    red = hz(rs.K[np.ix_(kr, kr)], rs.M[np.ix_(kr, kr)])[1:11]
    assert np.max(np.abs(red / full - 1)) < 0.01


def test_static_condensation_is_exact_at_the_boundary(model):
    rs = cbm.reduced_crankshaft(model=model, n_modes=4)
    held = [model.dof("journal_1", d) for d in fe.DOF_NAMES] + [model.dof("journal_5", d) for d in ("ux", "uy")]
    F = np.zeros(model.ndof)
    F[model.dof("pin_2", "uy")] = 1e4
    free = np.setdiff1d(np.arange(model.ndof), held)
    u = np.zeros(model.ndof)
    u[free] = np.linalg.solve(model.K[np.ix_(free, free)], F[free])
    hr = [rs.index(f"journal_1.{d}") for d in fe.DOF_NAMES] + [rs.index(f"journal_5.{d}") for d in ("ux", "uy")]
    fr = np.setdiff1d(np.arange(len(rs.dofs)), hr)
    Fr = rs.cb.T.T @ F
    q = np.zeros(len(rs.dofs))
    q[fr] = np.linalg.solve(rs.K[np.ix_(fr, fr)], Fr[fr])
    assert q[rs.index("pin_2.uy")] == pytest.approx(u[model.dof("pin_2", "uy")], rel=1e-8)
    np.testing.assert_allclose(rs.cb.T @ q, u, atol=1e-9 * np.abs(u).max())


def test_torsional_interface_against_lumped_chain(model):
    ts = cbm.torsional_interface(model=model, n_modes=6)
    assert ts.dofs[:5] == ["coupling.rz", "throw_1", "throw_2", "throw_3", "throw_4"]
    ones = np.r_[np.ones(5), np.zeros(6)]
    assert np.abs(ts.K @ ones).max() < 1e-6 * np.abs(ts.K).max()     # rigid rotation is free
    g = cbm.torsional_interface(model=model, n_modes=0)
    k, J = cbm.equivalent_chain(g)
    p = CrankTrainParams()
    # same order of magnitude as the hand-set chain (README: how they compare)
    assert 0.2 < k[0] / p.k_crank_input < 2.0
    for i in range(3):
        assert 0.3 < k[i + 1] / p.k_crank[i] < 3.0
    assert np.all((0.3 < J[1:] / p.J_throw[0]) & (J[1:] / p.J_throw[0] < 1.5))
    assert sum(J) == pytest.approx(model.inertia_about_axis(), rel=1e-6)


def test_singular_interior_is_reported():
    # two separate beams, the boundary holds only one of them
    x = np.array([[0, 0, 0.0], [0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.3]])
    sec = fe.CircularSection(0.02)
    els = [fe.Element("a", 0, 1, sec, (1, 0, 0)), fe.Element("b", 2, 3, sec, (1, 0, 0))]
    m = fe.assemble(x, els, [], fe.Material(), {})
    with pytest.raises(cbm.ReductionError, match="singular"):
        cbm.craig_bampton(m.M, m.K, list(range(6)), 2)
    with pytest.raises(cbm.ReductionError, match="n_modes"):
        cbm.craig_bampton(m.M, m.K, list(range(6)), 100)

"""The crank train's ``fe`` equations: the spinning FE body (:mod:`..spinning_body`) driven
at its frame by the coupling, carrying the four throws' joints at its deformed crank pins
and the films and rub at its five journals — one set of Lagrange equations over
z = (θ, q), θ the frame angle (= hub_c), q the body's coordinates in its frame.

* Throw k's joint acts at the pin's actual position P = R(θ − δ_k)·(x0_k + u_pin) in the
  cylinder frame: the ideal slider-crank s = P_x + √(l² − P_y²) (m_rot at the pin,
  m_rec on the piston), or the clearance joint's Lagrange equations on (P_x, P_y, ψ, s)
  with ψ, s eliminated. Either gives a 2 × 2 mass M_P and a force f_P on P; with
  P̈ = E·z̈ + c (E = ∂P/∂z: ĴP on θ, R(θ − δ_k) on the pin's coordinates) they add
  EᵀM_P E to the mass matrix and Eᵀ(f_P − M_P c) to the forces. So the journals' motion
  and the shaft's deflection enter the piston kinematics, and the reciprocating and
  rotating masses the shaft's lateral dynamics.
* Journal j at X = R(θ)·u_j (bearing frame): the film force about the reference state the
  bearing saw (stored in u in the body's frame with the frame's reference angle and
  speed, so that X_ref = R(θ_ref)·u_ref, V_ref = R(θ_ref)·(u̇_ref + ω_ref·Ĵu_ref)), the
  rub force at the centre and its friction moment on the journal's own spin
  θ̇ + u̇_rz(journal). Forces F act on q through R(θ)ᵀF, on θ through (ĴX)·F: the film's
  K and C rotated into the body frame, with the transport term, come out of this.
* The mass matrix's constant part (the body's M over the journals and modes) comes first
  in the LDLᵀ elimination's order: its factor is folded into constants when the code is
  generated (factored once); only the rows of the pins (their joints) and θ (the spin–
  elastic coupling b(q), the polar inertia J(q)) are factored at run time. Rigid journal
  support is its own variant: the journals are held, neither integrated nor solved for.

Damping βK (β of the lumped sections, as the shaft block's), throw drag c_abs on each
pin's spin, gravity on the body (the conrods' only on the clearance joints' small ends,
as in the lumped model).
"""
from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np

from .. import fillet_stress
from .. import spinning_body as sb
from .layout import FE_LAYOUT, JOURNAL_OUTPUTS, THROW_OUTPUTS
from .matrices import body_fillet_recovery, fe_body
from .model import _clearance_lagrange, _drive_torques, _film_and_rub, _ldl_apply, _ldl_factor, _record_throw, _rot

#: the body is the default geometry's (4 pins, 5 journals): its sizes and slots are FE_LAYOUT's
_L = FE_LAYOUT
_JH = np.array([[0.0, -1.0], [1.0, 0.0]])     # Ĵ: the quarter turn about z


def _quarter(v):
    return ca.vertcat(-v[1], v[0])


def coordinate_slots() -> list:
    """(coordinate slot, rate slot) in the state of each body coordinate (the body's
    ``coords`` order): journals 1–4 in the journal slots, journal 5 in the FE shaft's 5th
    journal slots, pins and modes in :func:`~.layout.idx_body`."""
    out, extra = [], 0
    for name in fe_body().coords:
        if name.startswith("journal_"):
            j = int(name.split("_")[1].split(".")[0]) - 1
            xy = ("ux", "uy").index(name.split(".")[1])
            slots = _L.idx_journal(j)
            out.append((slots[xy], slots[2 + xy]))
        else:
            out.append(_L.idx_body(extra))
            extra += 1
    return out


def _solve_order(body, rigid: bool) -> list:
    """z indices (0: θ, 1 + k: q_k) in elimination order: the constant rows first
    (journals, modes), then the pins and θ; rigid journals: without the journals."""
    kind = lambda c: 0 if c.startswith("journal_") else 1 if c.startswith("mode_") else 2
    order = sorted(range(body.n), key=lambda k: (kind(body.coords[k]), k))
    return [1 + k for k in order if not (rigid and kind(body.coords[k]) == 0)] + [0]


def _mv(A, v) -> list:
    """A·v for a constant numpy matrix A and a list v of SX (zeros of A skipped)."""
    return [sum((A[i, k] * v[k] for k in np.flatnonzero(A[i])), ca.SX(0.0)) for i in range(A.shape[0])]


def _dot(a, v):
    return sum((float(a[k]) * v[k] for k in np.flatnonzero(a)), ca.SX(0.0))


# ---- the body's own terms ----------------------------------------------------------------------
def _body_terms(body, par, th, om, q, qd):
    """Mass matrix A over z (lists; the hub_c inertia on θ) and the body's forces on z:
    inertia (Coriolis, centrifugal: :func:`..spinning_body.inertia_terms`, each product
    formed once here), gravity, elastic and damping βK."""
    n = body.n
    qv = ca.vertcat(*q)
    A = [[0.0] * (n + 1) for _ in range(n + 1)]
    Gq, Mcq = _mv(body.G, q), _mv(body.Mc, q)
    Gqd, GTqd = _mv(body.G, qd), _mv(body.G.T, qd)
    A[0][0] = body.J0 + par["J_hub_crank"] + 2 * _dot(body.a, q) + sum(q[k] * Mcq[k] for k in range(n))
    for k in range(n):
        A[0][1 + k] = A[1 + k][0] = body.s[k] + Gq[k]
        for m in range(n):
            A[1 + k][1 + m] = float(body.M[k, m])
    acq = [float(body.a[k]) + Mcq[k] for k in range(n)]
    th_i = -2 * om * sum(acq[k] * qd[k] for k in range(n)) - sum(qd[k] * Gqd[k] for k in range(n))
    q_i = [-om * (Gqd[k] - GTqd[k]) + om ** 2 * acq[k] for k in range(n)]
    th_g, q_g = sb.gravity_forces(body, th, qv, par["g"], ops=ca)
    beta = par["body_beta"][0]
    Kq = _mv(body.K, [q[k] + beta * qd[k] for k in range(n)])
    Q = [th_i + th_g] + [q_i[k] + q_g[k] - Kq[k] for k in range(n)]
    return A, Q


def _body_energy(body, par, th, om, q, qd, A):
    """Kinetic (with the hub) + elastic + gravitational energy of the body."""
    n = body.n
    zd = [om] + list(qd)
    T = 0.5 * sum(zd[i] * A[i][k] * zd[k] for i in range(n + 1) for k in range(n + 1) if not _zero(A[i][k]))
    V = 0.5 * sum(q[i] * float(body.K[i, k]) * q[k] for i in range(n) for k in range(n) if body.K[i, k] != 0)
    height = (ca.sin(th) * (body.static_moment[0] + _dot(body.grav_q[:, 0], q))
              + ca.cos(th) * (body.static_moment[1] + _dot(body.grav_q[:, 1], q)))
    return T + V + par["g"] * height


def _zero(v) -> bool:
    return isinstance(v, float) and v == 0.0


# ---- a throw's joint at its deformed pin -------------------------------------------------------
def _pin_kinematics(body, i, th, om, q, qd, slots_of, par):
    """Throw i's pin in the cylinder frame: P, Ṗ, E (2 × 3 over θ and the pin's two
    coordinates), c (P̈ = E·z̈ + c), the pin's coordinate indices."""
    kx, ky = slots_of[f"pin_{i + 1}.ux"], slots_of[f"pin_{i + 1}.uy"]
    x0 = body.pin_x0[f"pin_{i + 1}"]
    w = ca.vertcat(x0[0] + q[kx], x0[1] + q[ky])
    wd = ca.vertcat(qd[kx], qd[ky])
    R = _rot(th - par["cyl_angle"][i])
    P = ca.mtimes(R, w)
    Pd = ca.mtimes(R, om * _quarter(w) + wd)
    E = ca.horzcat(_quarter(P), R)
    c = ca.mtimes(R, 2 * om * _quarter(wd) - om ** 2 * w)
    return SimpleNamespace(P=P, Pd=Pd, E=E, c=c, k=(kx, ky), x0=x0)


def _ideal_pin_joint(par, i, pin, F_gas_i):
    """Ideal slider-crank on the pin at P: s = P_x + √(l² − P_y²); mass on P
    m_rot·I + m_rec·g gᵀ (g = ∂s/∂P), force g·(F_gas − m_rec·Ṗᵀ(∂²s/∂P²)Ṗ)."""
    l = par["l"]
    Py, Pdy = pin.P[1], pin.Pd[1]
    root = ca.sqrt(l ** 2 - Py ** 2)
    g = ca.vertcat(1.0, -Py / root)
    h = -l ** 2 * Pdy ** 2 / root ** 3                  # s̈ − gᵀP̈
    m_rot, m_rec = par["m_rot"][i], par["m_rec"][i]
    M_P = m_rot * ca.SX.eye(2) + m_rec * ca.mtimes(g, g.T)
    f_P = g * (F_gas_i - m_rec * h)
    return SimpleNamespace(M_P=M_P, f_P=f_P, g=g, h=h, root=root, s=pin.P[0] + root)


def _clearance_pin_joint(X, par, i, pin, F_gas_i):
    """Throw i's clearance joint on (P_x, P_y, ψ, s) with ψ, s eliminated: the mass M_P and
    force f_P on P and the terms ψ̈, s̈ need (ÿ = D_r − D_b·P̈)."""
    ipsi, is_, idpsi, ids, iimp = _L.idx_clear(i)
    c = ca.fmax(par["clearance"][i], 1e-9)
    m_se, m_rec, m_rot = par["m_small_end"][i], par["m_rec"][i], par["m_rot"][i]
    qs, qds, qdds = ca.SX.sym("q", 4), ca.SX.sym("qd", 4), ca.SX.sym("qdd", 4)
    local = _clearance_lagrange(par, i, qs, qds, qdds, c, (m_rot, m_se, m_rec - m_se), X[iimp], [0.0, 0.0],
                                F_gas_i, par["cyl_angle"][i], k=2)
    actual = ca.vertcat(pin.P, X[ipsi], X[is_], pin.Pd, X[idpsi], X[ids])
    Mq, rq, _, FN, Ff, pen, hdot, Tk = (ca.substitute(v, ca.vertcat(qs, qds), actual) for v in local)
    B_ = Mq[2:, :2]
    D_ = Mq[2:, 2:]
    det = D_[0, 0] * D_[1, 1] - D_[0, 1] * D_[1, 0]
    Dinv = ca.vertcat(ca.horzcat(D_[1, 1], -D_[0, 1]), ca.horzcat(-D_[1, 0], D_[0, 0])) / det
    Db, Dr = ca.mtimes(Dinv, B_), ca.mtimes(Dinv, rq[2:])
    M_P = Mq[:2, :2] - ca.mtimes(B_.T, Db)
    f_P = rq[:2] - ca.mtimes(B_.T, Dr)
    return SimpleNamespace(M_P=M_P, f_P=f_P, Db=Db, Dr=Dr, FN=FN, Ff=Ff, pen=pen, hdot=hdot, Tk=Tk, c=c,
                           iimp=iimp)


def _gas_force(U, par, i, x_now):
    """Gas force with its Jacobian about the gas FMU's piston position (as the lumped)."""
    return U[2 + i] + U[_L.U_SLOPE + i] * (x_now - U[_L.U_XREF + i])


def _throw(X, U, par, body, i, th, om, q, qd, slots_of):
    """Throw i: kinematics, both joints, the selected M_P, f_P and the gas force."""
    r, l = par["r"], par["l"]
    pin = _pin_kinematics(body, i, th, om, q, qd, slots_of, par)
    clear = par["clearance"][i] > 0.0
    _, is_, _, _, _ = _L.idx_clear(i)
    x_ideal = pin.P[0] + ca.sqrt(l ** 2 - pin.P[1] ** 2) - (l - r)
    F_gas_i = _gas_force(U, par, i, ca.if_else(clear, X[is_] - (l - r), x_ideal))
    ide = _ideal_pin_joint(par, i, pin, F_gas_i)
    cl = _clearance_pin_joint(X, par, i, pin, F_gas_i)
    M_P = ca.if_else(clear, cl.M_P, ide.M_P)
    f_P = ca.if_else(clear, cl.f_P, ide.f_P)
    return SimpleNamespace(pin=pin, ide=ide, cl=cl, clear=clear, M_P=M_P, f_P=f_P, F_gas=F_gas_i)


def _add_joint(A, Q, tw):
    """EᵀM_P E into A and Eᵀ(f_P − M_P c) into Q at (θ, pin x, pin y)."""
    E, M_P = tw.pin.E, tw.M_P
    EM = ca.mtimes(E.T, M_P)
    add_A = ca.mtimes(EM, E)
    add_Q = ca.mtimes(E.T, tw.f_P - ca.mtimes(M_P, tw.pin.c))
    idx = [0, 1 + tw.pin.k[0], 1 + tw.pin.k[1]]
    for a in range(3):
        Q[idx[a]] = Q[idx[a]] + add_Q[a]
        for b in range(3):
            A[idx[a]][idx[b]] = A[idx[a]][idx[b]] + add_A[a, b]


def _add_spin_load(Q, body, node, torque):
    """A torque about z at a node (on its spin θ + u_rz(node)): on θ and through T's row."""
    Q[0] = Q[0] + torque
    row = body.row(node, "rz")
    for k in np.flatnonzero(row):
        Q[1 + k] = Q[1 + k] + float(row[k]) * torque


def _spin(body, node, om, qd):
    """The spin speed of a node: θ̇ + u̇_rz(node)."""
    return om + _dot(body.row(node, "rz"), qd)


# ---- journals ---------------------------------------------------------------------------------
def _journal(U, par, body, j, th, om, q, qd, slots_of):
    """FE journal j (bearing port min(j, 4)): its centre in the bearing frame and the film
    and rub loads there (about the reference the bearing saw)."""
    jb = min(j, _L.n_journals - 1)
    kx, ky = slots_of[f"journal_{j + 1}.ux"], slots_of[f"journal_{j + 1}.uy"]
    u_j, ud_j = ca.vertcat(q[kx], q[ky]), ca.vertcat(qd[kx], qd[ky])
    R = _rot(th)
    Xj = ca.mtimes(R, u_j)
    Vj = ca.mtimes(R, ud_j + om * _quarter(u_j))
    r0 = 2 + _L.n_throws + 10 * _L.n_journals + 4 * jb
    R0 = _rot(U[_L.U_FRAME])
    u0, ud0 = ca.vertcat(U[r0], U[r0 + 1]), ca.vertcat(U[r0 + 2], U[r0 + 3])
    X0 = ca.mtimes(R0, u0)
    V0 = ca.mtimes(R0, ud0 + U[_L.U_FRAME + 1] * _quarter(u0))
    spin = _spin(body, f"journal_{j + 1}", om, qd)
    Fbx, Fby, F_rub, delta, M_rub = _film_and_rub(U, par, jb, (Xj[0], Xj[1]), (Vj[0], Vj[1]),
                                                  [X0[0], X0[1], V0[0], V0[1]], spin)
    F = ca.vertcat(Fbx + F_rub[0], Fby + F_rub[1])
    return SimpleNamespace(k=(kx, ky), X=Xj, V=Vj, F=F, F_body=ca.mtimes(R.T, F),
                           moment=ca.dot(_quarter(Xj), F), delta=delta, M_rub=M_rub, spin=spin)


def _throw_pass2(X, par, i, tw, zdd, th, q, dX, outs, energy):
    """Throw i at the solved accelerations: the clearance joint's ψ̈, s̈ (into dX), the
    throw's outputs (THROW_OUTPUTS; ``x_err``… against the ideal joint on the same pin
    motion), its joint's energy. Returns the impact-velocity entry."""
    r, l = par["r"], par["l"]
    pin, ide, cl, clear = tw.pin, tw.ide, tw.cl, tw.clear
    k0, k1 = pin.k
    Pdd = ca.mtimes(pin.E, ca.vertcat(zdd[0], zdd[1 + k0], zdd[1 + k1])) + pin.c
    yy = cl.Dr - ca.mtimes(cl.Db, Pdd)
    ipsi, is_, idpsi, ids, _ = _L.idx_clear(i)
    dX[ipsi] = ca.if_else(clear, X[idpsi], 0.0)
    dX[is_] = ca.if_else(clear, X[ids], 0.0)
    dX[idpsi] = ca.if_else(clear, yy[0], 0.0)
    dX[ids] = ca.if_else(clear, yy[1], 0.0)
    x_id = ide.s - (l - r)
    v_id = ca.dot(ide.g, pin.Pd)
    a_id = ca.dot(ide.g, Pdd) + ide.h
    x_cl, v_cl = X[is_] - (l - r), X[ids]
    F_rod = (tw.F_gas - par["m_rec"][i] * a_id) / (ide.root / l)
    t_dir = _JH @ (pin.x0 / np.hypot(*pin.x0))        # the pin's tangential direction (body frame)
    twist = (float(t_dir[0]) * q[k0] + float(t_dir[1]) * q[k1]) / float(np.hypot(*pin.x0))
    T_ideal = 0.5 * par["m_rot"][i] * ca.dot(pin.Pd, pin.Pd) + 0.5 * par["m_rec"][i] * v_id ** 2
    _record_throw(outs, energy, par, i, clear, th + par["crank_phase"][i] - par["cyl_angle"][i] + twist,
                  (x_cl, v_cl, yy[1]), (x_id, v_id, a_id), (cl.FN, cl.Ff, cl.pen, F_rod, cl.Tk, T_ideal, cl.c))
    return cl.iimp, cl.pen, cl.hdot


def _fillet_outputs(q) -> list:
    """σ_b and τ [Pa] of each journal and pin fillet (FILLET_OUTPUTS order) from the body's
    elastic field: the section forces R·q (:func:`~.matrices.body_fillet_recovery`), the
    fillets' factors K_b, K_t; of a fillet's two faces the one of the larger σ_eq."""
    sections, R = body_fillet_recovery()
    TM = _mv(R, q)
    per_face = []
    for i, sec in enumerate(sections):
        Mb = ca.sqrt(TM[3 * i + 1] ** 2 + TM[3 * i + 2] ** 2 + 1e-30)
        tau, sig = fillet_stress.fillet_stresses(TM[3 * i], Mb, sec.d, ops=ca)
        per_face.append((sec.group, sig, tau))
    worst = {}
    for group, sig, tau in per_face:
        if group in worst:
            s0, t0 = worst[group]
            a_wins = s0 ** 2 + 3 * t0 ** 2 >= sig ** 2 + 3 * tau ** 2
            worst[group] = (ca.if_else(a_wins, s0, sig), ca.if_else(a_wins, t0, tau))
        else:
            worst[group] = (sig, tau)
    journals = [f"journal_{j + 1}" for j in range(_L.n_fe_journals)]
    pins = [f"pin_{k + 1}" for k in range(_L.n_throws)]
    return ([worst[g][0] for g in journals] + [worst[g][1] for g in journals]
            + [worst[g][0] for g in pins] + [worst[g][1] for g in pins])


# ---- the whole fe model ------------------------------------------------------------------------
def body_equations(X, U, par, rigid: bool = False, damping_block: bool = False):
    """The fe variant: (ẋ entries, outputs in OUTPUT_NAMES order, impact-velocity entries),
    and with ``damping_block`` the films' damping block (M_J, C_J) of
    :func:`_film_damping_block` as a fourth. ``rigid``: the journals held centred
    (journal_support = rigid: no films, no rub; their coordinates are not integrated)."""
    if par.layout != _L:
        raise ValueError(f"the FE body is the default geometry's ({_L}), not {par.layout}")
    body = fe_body()
    slots = coordinate_slots()
    st = SimpleNamespace(q=[X[s] for s, _ in slots], qd=[X[r] for _, r in slots],
                         th=X[_L.idx_angle(1)], om=X[_L.idx_speed(1)], slots=slots,
                         slots_of={c: k for k, c in enumerate(body.coords)})
    st.phi_m = U[0] + U[1] * X[_L.IDX_TAU]           # motor angle extrapolated within the step
    st.T_me, st.T_cp = _drive_torques(par, st.phi_m, U[1], [X[_L.idx_angle(0)], st.th],
                                      [X[_L.idx_speed(0)], st.om])
    A, Q = _body_terms(body, par, st.th, st.om, st.q, st.qd)
    energy_body = _body_energy(body, par, st.th, st.om, st.q, st.qd, A)
    throws, journals = _loads(X, U, par, body, st, A, Q, rigid)
    zdd, solve = _accelerations(body, A, Q, rigid)
    dX = [ca.SX(0.0)] * _L.NX
    dX[_L.idx_angle(0)], dX[_L.idx_angle(1)] = X[_L.idx_speed(0)], st.om
    dX[_L.idx_speed(0)] = (st.T_me - st.T_cp) / par["J_hub_motor"]
    dX[_L.idx_speed(1)] = zdd[0]
    for k, (s, r) in enumerate(slots):
        if not (rigid and body.coords[k].startswith("journal_")):
            dX[s], dX[r] = st.qd[k], zdd[1 + k]
    outs = {nm: [] for nm in THROW_OUTPUTS}
    energy = SimpleNamespace(T_kin=0.5 * par["J_hub_motor"] * X[_L.idx_speed(0)] ** 2, max_pen=ca.SX(0.0),
                             V_el=0.5 * par["k_motor_shaft"] * (st.phi_m - X[_L.idx_angle(0)]) ** 2
                             + 0.5 * par["k_coupling"] * (X[_L.idx_angle(0)] - st.th) ** 2)
    imp_update = [_throw_pass2(X, par, i, tw, zdd, st.th, st.q, dX, outs, energy) for i, tw in enumerate(throws)]
    y = [st.T_me, st.T_cp - par["J_hub_crank"] * zdd[0]]          # crank-end torque: past the hub
    for nm in THROW_OUTPUTS:
        y += outs[nm]
    y += _journal_output_entries(body, st, journals)
    y += _fillet_outputs(st.q)
    y += [energy.T_kin + energy.V_el + energy_body, energy.max_pen]
    if damping_block:
        return dX, y, imp_update, _film_damping_block(U, st, journals, solve)
    return dX, y, imp_update


def _loads(X, U, par, body, st, A, Q, rigid):
    """Add the coupling torque, the throws' joints and drag, the journals' films and rub to
    the mass matrix A and the forces Q; returns (throws, journals)."""
    th, om, q, qd = st.th, st.om, st.q, st.qd
    Q[0] = Q[0] + st.T_cp
    throws = [_throw(X, U, par, body, i, th, om, q, qd, st.slots_of) for i in range(_L.n_throws)]
    for i, tw in enumerate(throws):
        _add_joint(A, Q, tw)
        _add_spin_load(Q, body, f"pin_{i + 1}", -par["c_abs"][i] * _spin(body, f"pin_{i + 1}", om, qd))
    journals = [] if rigid else [_journal(U, par, body, j, th, om, q, qd, st.slots_of) for j in range(_L.n_fe_journals)]
    for j, jr in enumerate(journals):
        Q[0] = Q[0] + jr.moment
        for a in range(2):
            Q[1 + jr.k[a]] = Q[1 + jr.k[a]] + jr.F_body[a]
        _add_spin_load(Q, body, f"journal_{j + 1}", jr.M_rub)
    return throws, journals


def _accelerations(body, A, Q, rigid):
    """z̈ = A⁻¹Q by LDLᵀ in :func:`_solve_order` (rigid journals: not solved for, at rest);
    returns (z̈, solve) with ``solve(b)`` = A⁻¹b over z by the same factor."""
    order = _solve_order(body, rigid)
    factor = _ldl_factor([[A[a][b] for b in order] for a in order])

    def solve(b):
        acc = _ldl_apply(factor, [b[a] for a in order])
        z = [ca.SX(0.0)] * (body.n + 1)
        for pos, a in enumerate(order):
            z[a] = acc[pos]
        return z
    return solve(Q), solve


def journal_coordinates() -> list:
    """The body coordinates (``coords`` indices) of the five journals' x, y, in journal order
    — the columns of the films' damping block (:func:`_film_damping_block`)."""
    coords = fe_body().coords
    return [coords.index(f"journal_{j + 1}.{d}") for j in range(_L.n_fe_journals) for d in ("ux", "uy")]


def journal_rate_slots() -> list:
    """The state slots of the journals' rates in :func:`journal_coordinates` order."""
    slots = coordinate_slots()
    return [slots[k][1] for k in journal_coordinates()]


def _film_damping_block(U, st, journals, solve):
    """The films' damping as the stepper's implicit part (:mod:`.imex`): (M_J, C_J) with
    ∂ẋ/∂u̇_J = −M_J·C_J over the journals' rates u̇_J (body frame, journal_coordinates
    order). C_J: block diagonal, R(θ)ᵀC_jR(θ) of each journal's film C_j (bearing frame:
    its ∂F/∂V, V = R(θ)(u̇ + θ̇Ĵu)); M_J (NX × N_LAT): the state rates of A⁻¹ on a unit
    force at each journal coordinate. The films' moment on θ (|X|·C ≈ 1e-4 m × C) and the
    transport term stay in the explicit part: they are not stiff."""
    n = _L.N_LAT
    C = ca.SX.zeros(n, n)
    R = _rot(st.th)
    for j in range(len(journals)):
        b0 = 2 + _L.n_throws + 10 * min(j, _L.n_journals - 1)
        Cj = ca.vertcat(ca.horzcat(U[b0 + 6], U[b0 + 7]), ca.horzcat(U[b0 + 8], U[b0 + 9]))
        C[2 * j:2 * j + 2, 2 * j:2 * j + 2] = ca.mtimes([R.T, Cj, R])
    M = ca.SX.zeros(_L.NX, n)
    body = fe_body()
    for m, k in enumerate(journal_coordinates()):
        unit = [0.0] * (body.n + 1)
        unit[1 + k] = 1.0
        z = solve(unit)
        M[_L.idx_speed(1), m] = z[0]
        for kk, (_, r) in enumerate(st.slots):
            M[r, m] = z[1 + kk]
    return M, C


def _journal_output_entries(body, st, journals) -> list:
    """The journal outputs (JOURNAL_OUTPUTS order) of bearing ports 1–4: centre and velocity
    in the bearing frame, spin, rub depth and friction moment (rigid: centred, no rub)."""
    outs_j = {nm: [] for nm in JOURNAL_OUTPUTS}
    for j in range(_L.n_journals):
        spin = _spin(body, f"journal_{j + 1}", st.om, st.qd)
        jr = journals[j] if journals else SimpleNamespace(X=[0.0, 0.0], V=[0.0, 0.0], spin=spin, delta=-1.0, M_rub=0.0)
        for name, v in zip(JOURNAL_OUTPUTS, (jr.X[0], jr.X[1], jr.V[0], jr.V[1], jr.spin, ca.fmax(0.0, jr.delta),
                                             jr.M_rub)):
            outs_j[name].append(ca.SX(v) if isinstance(v, float) else v)
    return [v for nm in JOURNAL_OUTPUTS for v in outs_j[nm]]

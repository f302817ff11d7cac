"""The crank train's equations as CasADi SX expressions of (x, u, p): state derivative,
outputs and the pin contacts' impact terms (:func:`_model`), built from

* :func:`_torsional_chain`: motor shaft, coupling and the shaft block's own torques,
  modal forces and energy;
* :func:`_throw_joint`: one throw's effective inertia and generalised force on its shaft
  row — the ideal joint, or the clearance joint (:func:`_clearance_joint`, Lagrange in
  :func:`_clearance_lagrange`, contact in :func:`_pin_contact`) with ψ, s eliminated;
* :func:`_shaft_block`: the shaft block's accelerations;
* :func:`_throw_reactions`, :func:`_throw_outputs`: the joint's accelerations, the
  big-end force on the crank pin and the throw's outputs;
* :func:`_lumped_journals`: the journals, loaded through :func:`_journal_forces`;
* the fe variant, the spinning FE body: :mod:`.model_body`.

The expressions are built in a fixed order from the same operations: the generated C
(:mod:`cosimshaft.fmubuild.cranktrain_c`) depends on it.
"""
from __future__ import annotations

from types import SimpleNamespace

import casadi as ca

from .. import crankshaft_fe
from .. import pin_contact as pc
from .. import slider_crank as sc
from .layout import BEARING_PORTS, JOURNAL_OUTPUTS, N_MODES, THROW_OUTPUTS

#: m, radius of the main journals at the bearings (the rub's slip speed ω·R): D/2 of the
#: default crankshaft's main journals, D = 89 mm (paper Table 2, the main bearings' D;
#: :meth:`cosimshaft.physics.crankshaft_fe.CrankshaftGeometry.default`) — 0.0445 m
JOURNAL_RADIUS = 0.5 * crankshaft_fe.CrankshaftGeometry.default().journals[0].d


# ---- small symbolic helpers ----------------------------------------------------------------
def _rot(a):
    return ca.vertcat(ca.horzcat(ca.cos(a), -ca.sin(a)), ca.horzcat(ca.sin(a), ca.cos(a)))


def _ldl_factor(A):
    """(L, D) of A = L·diag(D)·Lᵀ for a symmetric positive definite A (lists of SX, lower
    triangle read), unrolled; exact divisions for a diagonal A."""
    n = len(A)
    L = [[None] * n for _ in range(n)]
    D = [None] * n
    for j in range(n):
        D[j] = A[j][j] - sum(L[j][k] ** 2 * D[k] for k in range(j))
        for i in range(j + 1, n):
            L[i][j] = (A[i][j] - sum(L[i][k] * L[j][k] * D[k] for k in range(j))) / D[j]
    return L, D


def _ldl_apply(factor, b):
    """x with A x = b from A's :func:`_ldl_factor`."""
    L, D = factor
    n = len(b)
    z = []
    for i in range(n):
        z.append(b[i] - sum(L[i][k] * z[k] for k in range(i)))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = z[i] / D[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))
    return x


def _ldl_solve(A, b):
    """x with A x = b for a symmetric positive definite A (lists of SX, lower triangle
    read), by an unrolled LDLᵀ factorisation; exact divisions for a diagonal A."""
    return _ldl_apply(_ldl_factor(A), b)


def _matrix(par, name, n_cols):
    """Parameter array ``name`` of ``par`` (row-major) as a list of rows of n_cols entries."""
    v = par[name]
    return [[v[i * n_cols + j] for j in range(n_cols)] for i in range(len(v) // n_cols)]


# ---- the torsional chain ---------------------------------------------------------------------
def _gas_forces(X, U, par, phi):
    """Gas force on each piston with its Jacobian (like the film): F ≈ F_k + (dF/dx)·(x − x_k)
    within the step, x_k the piston position the gas FMU saw; slope 0 ⇒ the held F_k."""
    r, l, lay = par["r"], par["l"], par.layout
    F_gas = []
    for i in range(lay.n_throws):
        th_i = phi[2 + i] + par["crank_phase"][i] - par["cyl_angle"][i]
        x_now = ca.if_else(par["clearance"][i] > 0.0, X[lay.idx_clear(i)[1]] - (l - r),
                           sc.displacement(th_i, r, l, ca))
        F_gas.append(U[2 + i] + U[lay.U_SLOPE + i] * (x_now - U[lay.U_XREF + i]))
    return F_gas


def _drive_torques(par, phi_m, om_m, phi, om):
    """Torques of the motor shaft (rotor → hub_m) and the coupling (hub_m → hub_c)."""
    T_me = par["k_motor_shaft"] * (phi_m - phi[0]) + par["c_motor_shaft"] * (om_m - om[0])
    T_cp = par["k_coupling"] * (phi[0] - phi[1]) + par["c_coupling"] * (om[0] - om[1])
    return T_me, T_cp


def _torsional_chain(X, U, par):
    """Angles, speeds, gas forces, the section torques T_me (motor shaft), T_cp (coupling),
    the shaft block's matrices (S, Mbm), elastic + damping torques T_sh, modal forces f_m
    and the chain's elastic and kinetic energy (throws' joints not yet included)."""
    lay = par.layout
    phi = [X[lay.idx_angle(k)] for k in range(lay.N_CHAIN)]
    om = [X[lay.idx_speed(k)] for k in range(lay.N_CHAIN)]
    tau = X[lay.IDX_TAU]
    phi_m = U[0] + U[1] * tau                    # motor angle extrapolated within the step
    om_m = U[1]
    F_gas = _gas_forces(X, U, par, phi)
    T_me, T_cp = _drive_torques(par, phi_m, om_m, phi, om)
    # shaft block hub_c → throws: angles relative to hub_c (a rigid rotation is free)
    ns = lay.N_SHAFT
    S_, Mbm = _matrix(par, "shaft_S", ns), _matrix(par, "shaft_Mbm", N_MODES)
    K_, C_ = _matrix(par, "shaft_K", ns), _matrix(par, "shaft_C", ns)
    d = [phi[1 + k] - phi[1] for k in range(ns)]
    dv = [om[1 + k] - om[1] for k in range(ns)]
    T_sh = [sum(K_[i][k] * d[k] + C_[i][k] * dv[k] for k in range(1, ns)) for i in range(ns)]
    eta = [X[lay.idx_mode(m)[0]] for m in range(N_MODES)]
    etad = [X[lay.idx_mode(m)[1]] for m in range(N_MODES)]
    f_m = [-par["shaft_w2"][m] * eta[m] - par["shaft_cm"][m] * etad[m] for m in range(N_MODES)]
    V_el = (0.5 * par["k_motor_shaft"] * (phi_m - phi[0]) ** 2 + 0.5 * par["k_coupling"] * (phi[0] - phi[1]) ** 2
            + 0.5 * sum(d[i] * K_[i][k] * d[k] for i in range(1, ns) for k in range(1, ns))
            + 0.5 * sum(par["shaft_w2"][m] * eta[m] ** 2 for m in range(N_MODES)))
    wb = [om[1 + k] for k in range(ns)]
    v_mode = [sum(Mbm[i][m] * wb[i] for i in range(ns)) + etad[m] for m in range(N_MODES)]
    T_kin = (0.5 * par["J_hub_motor"] * om[0] ** 2 + 0.5 * par["J_hub_crank"] * om[1] ** 2
             + 0.5 * sum(wb[i] * S_[i][k] * wb[k] for i in range(ns) for k in range(ns))
             + 0.5 * sum(v ** 2 for v in v_mode))
    return SimpleNamespace(phi=phi, om=om, F_gas=F_gas, T_me=T_me, T_cp=T_cp, S=S_, Mbm=Mbm, T_sh=T_sh,
                           etad=etad, f_m=f_m, V_el=V_el, T_kin=T_kin)


def _shaft_block(par, chain, thr, M_rub, dX):
    """Solve the shaft block, η̈ = f_m − M_mb q̈_b, (S + diag(J_hub_crank, m_eff)) q̈_b =
    Q_shaft − M_bm f_m, into dX (hub_c, modes); ``M_rub``: the rub friction moment on each
    throw row. Returns (q̈_b, crank-end torque)."""
    lay = par.layout
    ns, Mbm, f_m = lay.N_SHAFT, chain.Mbm, chain.f_m
    m_eff = [tr["m_eff"] for tr in thr]
    Q_shaft = [chain.T_cp - chain.T_sh[0]] + [thr[i]["f_eff"] + M_rub[i] - chain.T_sh[1 + i]
                                              for i in range(lay.n_throws)]
    Q_shaft = [Q_shaft[k] - sum(Mbm[k][m] * f_m[m] for m in range(N_MODES)) for k in range(ns)]
    A = [[chain.S[i][k] + (([par["J_hub_crank"]] + m_eff)[i] if i == k else 0.0) for k in range(ns)]
         for i in range(ns)]
    acc = _ldl_solve(A, Q_shaft)
    dX[lay.idx_speed(1)] = acc[0]
    # crank-end torque: what hub_c passes into the shaft at the coupling seat (lumped:
    # the hub_c → throw 1 section torque; fe: includes the seat's share of the shaft's
    # consistent mass, not only the elastic + damping torque T_sh[0])
    T_ce = chain.T_cp - par["J_hub_crank"] * acc[0]
    for m in range(N_MODES):
        ie, ied = lay.idx_mode(m)
        dX[ie] = chain.etad[m]
        dX[ied] = f_m[m] - sum(Mbm[k][m] * acc[k] for k in range(ns))
    return acc, T_ce


# ---- one throw's joint ----------------------------------------------------------------------
def _pin_contact(par, i, B, dB, Cp, psi_d, s_d, c, v_imp):
    """Pin (crosshead, at Cp) ↔ bushing (conrod small end, at B) contact of throw i, the
    conrod turning with psi_d and the crosshead sliding with s_d: (F_pin, F_bush, friction
    moment on the conrod, normal force, friction force, penetration, its rate)."""
    e = Cp - B
    dist = ca.sqrt(ca.dot(e, e) + 1e-24)
    n = e / dist
    t = ca.vertcat(-n[1], n[0])
    pen = dist - c
    dC = ca.vertcat(s_d, 0.0)
    hdot = ca.dot(dC - dB, n)
    R_b = par["R_pin"] + c
    v_t = ca.dot(dC - dB, t) - psi_d * R_b
    FN = pc.normal_force(par["model"][i], pen, hdot, v_imp, K_ln=par["K_ln"][i],
                         restitution=par["restitution"][i], clearance=c, E_eff=par["E_eff"],
                         length=par["L_pin"], C_max=par["C_max"], h_max=par["h_max"], ops=ca)
    mu = pc.friction_coefficient(v_t, par["mu_s"], par["mu_d"], par["v_s"], par["v_d"], ops=ca)
    Ff = mu * FN
    F_pin = -FN * n + Ff * t                   # on the pin (crosshead)
    F_bush = -F_pin                            # on the bushing (conrod small end)
    M_bush = -R_b * Ff                         # friction moment on the conrod
    return F_pin, F_bush, M_bush, FN, Ff, pen, hdot


def _clearance_lagrange(par, i, qs, qds, qdds, c, masses, v_imp, Q_head, F_gas_i, dlt, k=1):
    """Lagrange's equations of throw i's clearance joint on the local symbols qs (CasADi
    differentiates w.r.t. pure symbols only) and their rates: the crank pin's k coordinates
    (k = 1: the crank angle θ, the pin at r·(cos θ, sin θ); k = 2: the pin's position in
    the cylinder frame), the conrod angle ψ and the crosshead position s. Returns the mass
    matrix Mq, the rest rq, the big-end reaction R_cl (in qdds), contact terms and the
    joint's kinetic energy. ``masses``: (m_rot, m_se, m_xh) at the pin, small end and
    crosshead; ``Q_head``: the generalised forces on the pin's coordinates (k)."""
    r, l = par["r"], par["l"]
    m_rot, m_se, m_xh = masses
    if k == 1:
        Pp = ca.vertcat(r * ca.cos(qs[0]), r * ca.sin(qs[0]))
        T_rot = 0.5 * m_rot * r ** 2 * qds[0] ** 2
    else:
        Pp = ca.vertcat(qs[0], qs[1])
        T_rot = 0.5 * m_rot * (qds[0] ** 2 + qds[1] ** 2)
    psis, ss = qs[k], qs[k + 1]
    B = Pp + l * ca.vertcat(ca.cos(psis), ca.sin(psis))
    Cp = ca.vertcat(ss, 0.0)
    dB = ca.jtimes(B, qs, qds)
    # throw inertia (J_throw or the FE shaft's) sits in the shaft block
    Tk = T_rot + 0.5 * m_se * ca.dot(dB, dB) + 0.5 * m_xh * qds[k + 1] ** 2
    F_pin, F_bush, M_bush, FN, Ff, pen, hdot = _pin_contact(par, i, B, dB, Cp, qds[k], qds[k + 1], c, v_imp)
    g_loc = ca.vertcat(-par["g"] * ca.sin(dlt), -par["g"] * ca.cos(dlt))
    Qc = (ca.mtimes(ca.jacobian(B, qs).T, F_bush + m_se * g_loc) + ca.mtimes(ca.jacobian(Cp, qs).T, F_pin)
          + ca.vertcat(*Q_head, M_bush, F_gas_i))
    Mq = ca.hessian(Tk, qds)[0]
    bq = ca.mtimes(ca.jacobian(ca.gradient(Tk, qds), qs), qds) - ca.gradient(Tk, qs)
    rq = Qc - bq
    ddB = ca.jtimes(dB, qs, qds) + ca.mtimes(ca.jacobian(B, qs), qdds)
    # big-end reaction on the crank pin: conrod (point mass m_se at B, massless rod)
    R_cl = F_bush + m_se * g_loc - m_se * ddB
    return Mq, rq, R_cl, FN, Ff, pen, hdot, Tk


def _clearance_joint(X, par, i, th, w, m_rot, m_rec, Q_abs, F_gas_i, dlt):
    """Throw i's clearance joint on the actual coordinates, (ψ, s) eliminated: the terms
    θ̈ needs (a, b, D⁻¹b, D⁻¹r1) and what pass 2 reads."""
    ipsi, is_, idpsi, ids, iimp = par.layout.idx_clear(i)
    v_imp = X[iimp]
    c = ca.fmax(par["clearance"][i], 1e-9)
    m_se = par["m_small_end"][i]
    m_xh = m_rec - m_se
    qs, qds, qdds = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("qdd", 3)
    local = _clearance_lagrange(par, i, qs, qds, qdds, c, (m_rot, m_se, m_xh), v_imp, [Q_abs], F_gas_i, dlt)
    # substituted by the actual coordinates
    actual = ca.vertcat(th, X[ipsi], X[is_], w, X[idpsi], X[ids])
    sub = lambda ex: ca.substitute(ex, ca.vertcat(qs, qds), actual)
    Mq, rq, R_cl, FN, Ff, pen, hdot, Tk = (sub(v) for v in local)
    # eliminate (ψ, s): [a bᵀ; b D]·(θ̈, ÿ) = (r0, r1) → ÿ = D⁻¹(r1 − b θ̈)
    a_, b_ = Mq[0, 0], Mq[1:, 0]
    D_ = Mq[1:, 1:]
    det = D_[0, 0] * D_[1, 1] - D_[0, 1] * D_[1, 0]
    Dinv = ca.vertcat(ca.horzcat(D_[1, 1], -D_[0, 1]), ca.horzcat(-D_[1, 0], D_[0, 0])) / det
    Db = ca.mtimes(Dinv, b_)
    Dr = ca.mtimes(Dinv, rq[1:])
    return dict(a=a_, b=b_, r0=rq[0], Db=Db, Dr=Dr, R_cl=R_cl, qdds=qdds, FN=FN, Ff=Ff, pen=pen, hdot=hdot,
                Tk=Tk, c=c, iimp=iimp)


def _throw_joint(X, par, i, phi, om, F_gas_i):
    """Pass 1, throw i: its effective inertia ``m_eff`` and generalised force ``f_eff`` on
    its shaft row beyond the shaft's own torques (ideal joint, or the clearance joint with
    ψ, s eliminated), and the terms pass 2 needs."""
    r, l = par["r"], par["l"]
    gam, dlt = par["crank_phase"][i], par["cyl_angle"][i]
    th = phi[2 + i] + gam - dlt
    w = om[2 + i]
    m_rec, m_rot = par["m_rec"][i], par["m_rot"][i]
    Q_abs = -par["c_abs"][i] * w
    # -- ideal joint --------------------------------------------------------------------
    xp = sc.dx_dtheta(th, r, l, ca)
    xpp = sc.d2x_dtheta2(th, r, l, ca)
    m_id = m_rot * r ** 2 + m_rec * xp ** 2
    f_id = Q_abs + F_gas_i * xp - m_rec * xp * xpp * w ** 2
    # -- clearance joint ----------------------------------------------------------------
    cl = _clearance_joint(X, par, i, th, w, m_rot, m_rec, Q_abs, F_gas_i, dlt)
    clear = par["clearance"][i] > 0.0
    m_eff = ca.if_else(clear, cl["a"] - ca.dot(cl["b"], cl["Db"]), m_id)
    f_eff = ca.if_else(clear, cl["r0"] - ca.dot(cl["b"], cl["Dr"]), f_id)
    return dict(cl, th=th, w=w, xp=xp, xpp=xpp, m_id=m_id, clear=clear, m_eff=m_eff, f_eff=f_eff)


def _ideal_piston_acc(tr, alpha):
    """Piston acceleration of the ideal joint for the crank acceleration alpha."""
    return tr["xpp"] * tr["w"] ** 2 + tr["xp"] * alpha


def _throw_reactions(X, par, i, tr, alpha, F_gas_i, dX):
    """Pass 2, throw i at crank acceleration alpha: the clearance joint's ψ̈, s̈ (into dX,
    zero for the ideal joint) and the big-end force on the crank pin (bearing frame).
    Returns (big-end force, (ψ̈, s̈), ideal joint's rod force)."""
    r, l = par["r"], par["l"]
    th, clear = tr["th"], tr["clear"]
    dlt, m_rec = par["cyl_angle"][i], par["m_rec"][i]
    ipsi, is_, idpsi, ids, _ = par.layout.idx_clear(i)
    # ideal joint: the piston follows the crank
    s_id = r * ca.cos(th) + ca.sqrt(l ** 2 - (r * ca.sin(th)) ** 2)
    pin_id = ca.vertcat(r * ca.cos(th), r * ca.sin(th))
    u_rod = (ca.vertcat(s_id, 0.0) - pin_id) / l
    F_rod = (F_gas_i - m_rec * _ideal_piston_acc(tr, alpha)) / u_rod[0]
    R_id = F_rod * u_rod                                      # on the crank pin, cylinder frame
    # clearance joint: ψ̈, s̈ back-substituted
    yy = tr["Dr"] - tr["Db"] * alpha
    R_cl = ca.substitute(tr["R_cl"], tr["qdds"], ca.vertcat(alpha, yy))
    ds, dpsi = X[ids], X[idpsi]
    dX[ipsi] = ca.if_else(clear, dpsi, 0.0)
    dX[is_] = ca.if_else(clear, ds, 0.0)
    dX[idpsi] = ca.if_else(clear, yy[0], 0.0)
    dX[ids] = ca.if_else(clear, yy[1], 0.0)
    R_loc = ca.if_else(clear, R_cl, R_id)
    return ca.mtimes(_rot(dlt), R_loc), yy, F_rod


def _record_throw(outs, energy, par, i, clear, theta, clearance_joint, ideal_joint, contact):
    """Append throw i's outputs (THROW_OUTPUTS) to ``outs`` and its joint's energy to
    ``energy`` (T_kin, V_el, max_pen): the crank angle ``theta``, the clearance joint's
    piston (x, v, a), the ideal joint's on the same crank or pin motion (x, v, a), and
    ``contact`` = (normal force, friction force, penetration, the ideal joint's rod force,
    the clearance joint's and the ideal joint's kinetic energy, the clearance)."""
    x_cl, v_cl, a_cl = clearance_joint
    x_id, v_id, a_id = ideal_joint
    FN, Ff, pen, F_rod, T_clear, T_ideal, c = contact
    outs["theta"].append(theta)
    outs["x"].append(ca.if_else(clear, x_cl, x_id))
    outs["v"].append(ca.if_else(clear, v_cl, v_id))
    outs["a"].append(ca.if_else(clear, a_cl, a_id))
    outs["x_err"].append(ca.if_else(clear, x_cl - x_id, 0.0))
    outs["v_err"].append(ca.if_else(clear, v_cl - v_id, 0.0))
    outs["a_err"].append(ca.if_else(clear, a_cl - a_id, 0.0))
    outs["F_contact"].append(ca.if_else(clear, FN, ca.fabs(F_rod)))
    outs["pen"].append(ca.if_else(clear, ca.fmax(pen, 0.0), 0.0))
    outs["F_friction"].append(ca.if_else(clear, Ff, 0.0))
    outs["contact"].append(ca.if_else(clear, ca.if_else(pen > 0, 1.0, 0.0), 1.0))
    # energy (kinetic + elastic), for the conservation test
    energy.T_kin += ca.if_else(clear, T_clear, T_ideal)
    energy.V_el += ca.if_else(clear, ca.if_else(pen > 0, 0.4 * par["K_ln"][i] * ca.fmax(pen, 0) ** 2.5, 0.0), 0.0)
    energy.max_pen = ca.fmax(energy.max_pen, ca.if_else(clear, ca.fmax(pen, 0.0) / c, 0.0))


def _throw_outputs(X, par, i, tr, alpha, yy, F_rod, outs, energy):
    """Append throw i's outputs (THROW_OUTPUTS) to ``outs``; add its joint's energy to
    ``energy`` (T_kin, V_el) and its penetration ratio to ``energy.max_pen``. Returns the
    impact-velocity entry (state index, penetration, rate)."""
    r, l = par["r"], par["l"]
    th, w, xp, clear, c = tr["th"], tr["w"], tr["xp"], tr["clear"], tr["c"]
    FN, Ff, pen = tr["FN"], tr["Ff"], tr["pen"]
    _, is_, _, ids, _ = par.layout.idx_clear(i)
    s, ds = X[is_], X[ids]
    x_id = sc.displacement(th, r, l, ca)
    v_id = xp * w
    a_id = _ideal_piston_acc(tr, alpha)
    x_cl = s - (l - r)
    _record_throw(outs, energy, par, i, clear, th, (x_cl, ds, yy[1]), (x_id, v_id, a_id),
                  (FN, Ff, pen, F_rod, tr["Tk"], 0.5 * tr["m_id"] * w ** 2, c))
    return tr["iimp"], pen, tr["hdot"]


# ---- the journals ---------------------------------------------------------------------------
def _journal_forces(X, U, par, om, j, jb):
    """Film and rub forces on journal j (state X, bearing frame) from bearing jb's ports in
    U, about the reference state the stepper stored in U (:func:`_film_and_rub`).
    Returns (F_film_x, F_film_y, F_rub, delta, M_rub)."""
    ix, iy, ivx, ivy = par.layout.idx_journal(j)
    r0 = par.layout.N_FILM_U + 4 * jb
    ref = [U[r0 + k] for k in range(4)]
    return _film_and_rub(U, par, jb, (X[ix], X[iy]), (X[ivx], X[ivy]), ref, om[2 + jb])


def _film_and_rub(U, par, jb, q, v, ref, spin):
    """Film and rub forces on a journal at q, moving with v (bearing frame, m, m/s), spinning
    with ``spin`` [rad/s], from bearing jb's ports in U.

    Film: F ≈ F_k − K·Δq − C·Δq̇ about the reference state ``ref`` = (x, y, vx, vy) the
    bearing saw (the Jacobian-augmented coupling). Rub: a stiff, damped contact once the
    eccentricity exceeds the bearing clearance, with Coulomb friction (tanh-smoothed)
    against the journal surface's slip. The friction acts at the contact point, R·n from
    the centre: on the centre as a force and on the spin as the moment R·(n × F_t) =
    −μ·F_n·R·tanh(v_slide/v_ref). Returns (F_film_x, F_film_y, F_rub, delta, M_rub)."""
    nb = len(BEARING_PORTS)
    b0 = 2 + par.layout.n_throws + nb * jb
    Fx, Fy, Kxx, Kxy, Kyx, Kyy, Cxx, Cxy, Cyx, Cyy = [U[b0 + m] for m in range(nb)]
    dxj, dyj = q[0] - ref[0], q[1] - ref[1]
    dvx, dvy = v[0] - ref[2], v[1] - ref[3]
    Fbx = Fx - Kxx * dxj - Kxy * dyj - Cxx * dvx - Cxy * dvy
    Fby = Fy - Kyx * dxj - Kyy * dyj - Cyx * dvx - Cyy * dvy
    qj = ca.vertcat(q[0], q[1])
    vj = ca.vertcat(v[0], v[1])
    ecc = ca.sqrt(ca.dot(qj, qj) + 1e-30)
    nj = qj / ecc
    tj = ca.vertcat(-nj[1], nj[0])
    delta = ecc - par["c_bearing"][jb]
    Fn_rub = ca.if_else(delta > 0, ca.fmax(par["K_rub"] * delta + par["C_rub"] * ca.dot(vj, nj), 0.0), 0.0)
    # journal surface slides with ω·R relative to the bush: friction opposes it
    v_slide = spin * JOURNAL_RADIUS + ca.dot(vj, tj)
    F_t = par["mu_rub"] * Fn_rub * ca.tanh(v_slide / 1e-2)       # friction magnitude, along −t
    F_rub = -Fn_rub * nj - F_t * tj
    M_rub = -F_t * JOURNAL_RADIUS
    return Fbx, Fby, F_rub, delta, M_rub


def _journal_loads(X, U, par, om) -> list:
    """Film and rub loads of the lumped journals: ``(jb, loads)`` per journal, ``jb`` the
    bearing (and throw) whose film and spin it shares."""
    return [(j, _journal_forces(X, U, par, om, j, j)) for j in range(par.layout.n_journals)]


def _rub_moments(loads, n_throws) -> list:
    """The rub friction moment on each throw's spin row of the shaft block: a journal's
    moment acts on the throw whose speed is its spin (the torsional chain has no
    journal DOFs of its own)."""
    M = [0.0] * n_throws
    for jb, (_, _, _, _, M_rub) in loads:
        M[jb] = M[jb] + M_rub
    return M


def _journal_outputs(outs, X, om, j, delta, M_rub, lay):
    """Append journal j's outputs (JOURNAL_OUTPUTS order: centre, velocity, spin, rub
    depth, rub friction moment); ``lay`` the :class:`~.layout.Layout`."""
    ix, iy, ivx, ivy = lay.idx_journal(j)
    for name, v in zip(JOURNAL_OUTPUTS, (X[ix], X[iy], X[ivx], X[ivy], om[2 + j], ca.fmax(0.0, delta), M_rub)):
        outs[name].append(v)


def _lumped_journals(X, par, om, big_end, loads, dX, outs_j):
    """Lumped journals: m_j·q̈ = R_j + F_film + F_rub − m_j·g·ŷ (journal 5, ζ inert)."""
    free, lay = par["film"], par.layout
    for j in range(lay.n_journals):
        ix, iy, ivx, ivy = lay.idx_journal(j)
        Fbx, Fby, F_rub, delta, M_rub = loads[j][1]
        m = par["m_journal"][j]
        dX[ix], dX[iy] = free * X[ivx], free * X[ivy]
        dX[ivx] = free * ((big_end[j][0] + Fbx + F_rub[0]) / m)
        dX[ivy] = free * ((big_end[j][1] + Fby + F_rub[1]) / m - par["g"])
        _journal_outputs(outs_j, X, om, j, delta, M_rub, lay)


# ---- the lumped model --------------------------------------------------------------------------
def _lumped_equations(X, U, par):
    """The lumped chain and journals: (ẋ entries, outputs, impact-velocity entries)."""
    lay = par.layout
    chain = _torsional_chain(X, U, par)
    dX = [ca.SX(0.0)] * lay.NX
    dX[lay.idx_speed(0)] = (chain.T_me - chain.T_cp) / par["J_hub_motor"]
    for k in range(lay.N_CHAIN):
        dX[lay.idx_angle(k)] = chain.om[k]
    # pass 1: each throw's effective inertia and generalised force on its shaft row
    thr = [_throw_joint(X, par, i, chain.phi, chain.om, chain.F_gas[i]) for i in range(lay.n_throws)]
    loads = _journal_loads(X, U, par, chain.om)      # film and rub: states only
    acc, T_ce = _shaft_block(par, chain, thr, _rub_moments(loads, lay.n_throws), dX)
    # pass 2: per throw, the joint's accelerations and reactions
    outs = {n: [] for n in THROW_OUTPUTS}
    big_end = []                      # force of the conrod on the crank pin, bearing frame
    imp_update = []
    energy = SimpleNamespace(T_kin=chain.T_kin, V_el=chain.V_el, max_pen=ca.SX(0.0))
    for i in range(lay.n_throws):
        alpha = acc[1 + i]
        dX[lay.idx_speed(2 + i)] = alpha
        R_big, yy, F_rod = _throw_reactions(X, par, i, thr[i], alpha, chain.F_gas[i], dX)
        big_end.append(R_big)
        imp_update.append(_throw_outputs(X, par, i, thr[i], alpha, yy, F_rod, outs, energy))
    outs_j = {n: [] for n in JOURNAL_OUTPUTS}
    _lumped_journals(X, par, chain.om, big_end, loads, dX, outs_j)
    y = [chain.T_me, T_ce]
    for nme in THROW_OUTPUTS:
        y += outs[nme]
    for nme in JOURNAL_OUTPUTS:
        y += outs_j[nme]
    y += [ca.SX(0.0)] * sum(n for _, n in lay.FILLET_OUTPUTS)     # fillet stresses: the FE body's
    y += [energy.T_kin + energy.V_el, energy.max_pen]
    return dX, y, imp_update

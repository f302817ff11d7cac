r"""Steady periodic response of the crank train linearised along its rigid rotation:
Hill's method on the stepper's own Jacobian (any shaft variant, ideal pins).

Along the rigid rotation x_r(θ) (every angle θ + its offset, speeds Ω, nothing deflected)
the stepper's right-hand side f splits into the excitation b(θ) = f(x_r, u(θ)) − ẋ_r (gas
forces, the reciprocating masses' inertia torque, unbalance) and the linearisation
A(θ) = ∂f/∂x, both periodic in θ = Ωt. The periodic response δx(θ) = Σ X_k e^{ikθ} solves,
harmonic by harmonic,

    ikΩ X_k − Σ_j A_j X_{k−j} = b_k,       k = −H … H,

with A_j, b_k the Fourier coefficients over one revolution. This keeps what a mean-inertia
linearisation drops: the reciprocating masses' inertia varying over the revolution (it
modulates the torsional modes at 2Ω, 4Ω …) and, on the spinning FE body, the films'
anisotropy turning in the body frame. What it leaves out: products of the vibration with
itself (a second-order effect at these amplitudes). The gas forces' dependence on the
vibration enters when the caller gives their slope dF/dx (:func:`indicator_gas_force`; a
recorded gas force carries it already).
"""
from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from .layout import _U_SLOPE, _U_XREF, IDX_TAU, N_CHAIN, NU, NX, idx_angle, idx_speed
from .params import CrankTrainParams
from .stepper import initial_state


def _angles() -> np.ndarray:
    e = np.zeros(NX)
    e[[idx_angle(k) for k in range(N_CHAIN)]] = 1.0
    return e


_LIN: dict = {}


def _linearisation(p: CrankTrainParams):
    """(f, ∂f/∂x) as a CasADi Function of (x, u) with p's parameter vector numeric (so
    CasADi folds what p switches off), and the rigid rotation's state at p.omega0. The
    parameter vector does not hold omega0, so one Function serves every speed (built once
    per parameter vector)."""
    from .matrices import param_vector, shaft_matrices
    from .stepper import functions, uses_lateral_block

    pvec = np.asarray(param_vector(p), float).ravel()
    key = pvec.tobytes()
    rigid = replace(p, T_initial=0.0)                 # the rigid rotation: no pre-twist
    x0 = np.asarray(initial_state(rigid, shaft_matrices(p)["K"][1:, 1:], fe_on=float(p.shaft_model == "fe")), float)
    x0[IDX_TAU] = 0.0
    if key not in _LIN:
        f = functions(uses_lateral_block(p))[0]
        xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
        rhs = f(xs, us, pvec)
        J = ca.jacobian(rhs, xs)
        full = ca.Function("rhs_jac", [xs, us], [J])
        # the states that take part, from the Jacobian at a few angles of a rotation
        u = np.zeros(NU)
        samples = np.array([np.asarray(full(x0 + th * _angles(), u)) for th in (0.3, 1.9, 4.1)])
        keep = _dynamic_states(samples)
        _LIN.clear()                                   # one parameter vector at a time
        _LIN[key] = (ca.Function("rhs_jac_kept", [xs, us], [rhs[keep], J[keep, keep]]), keep)
    fA, keep = _LIN[key]
    return fA, keep, x0


def _dynamic_states(A) -> list:
    """The states the crank-end torque depends on: pruned until none is left whose row is
    zero (inert slots, constants, the step time), then only those that reach the drive
    line's angles and speeds through the Jacobian (the lumped journals, driven by the
    throws but feeding nothing back, drop out: the subsystem kept is closed, so exactly)."""
    keep = [k for k in range(NX) if k != IDX_TAU]
    while True:
        sub = A[:, keep][:, :, keep]
        alive = [k for n, k in enumerate(keep) if np.any(sub[:, n, :])]
        if alive == keep:
            break
        keep = alive
    coupled = np.any(A != 0, axis=0)                  # coupled[i, j]: state j drives state i
    reach = {idx_angle(0), idx_angle(1), idx_speed(0), idx_speed(1)} & set(keep)
    while True:
        more = {j for i in reach for j in keep if coupled[i, j]} - reach
        if not more:
            return [k for k in keep if k in reach]
        reach |= more


def periodic_response(p: CrankTrainParams, gas_force, base_u=None, n_harmonics: int = 14,
                      n_samples: int | None = None) -> dict:
    """The crank train's steady periodic response at p.omega0, linearised along its rigid
    rotation (module doc).

    Parameters
    ----------
    p : CrankTrainParams
        The train; ``omega0`` [rad/s] the running speed; pins must be ideal (clearance 0).
    gas_force : callable
        ``gas_force(theta)``: the throws' gas forces [N] at crank angle θ [rad] (the
        co-simulation's ``F_gas_i`` as a function of the frame angle), or a triple
        (F [N], dF/dx [N/m], x_ref [m]) of arrays, whose slope about x_ref enters the
        linearisation (:func:`indicator_gas_force`).
    base_u : array_like, optional
        The input vector's other entries (films, references); None: zeros.
    n_harmonics : int
        H, the highest harmonic solved for.
    n_samples : int, optional
        Angles per revolution of the Fourier coefficients (default 8H).

    Returns
    -------
    dict
        ``X``: complex amplitudes (k = 0 … H, rows) over ``states`` (the state indices
        that take part; δx ≈ Re Σ X_k e^{ikθ}, X_0 real, the others doubled), ``omega``.

    Raises
    ------
    ValueError
        A pin clearance > 0 (its joint has no linearisation along the rigid rotation).
    """
    if any(c > 0 for c in p.clearance):
        raise ValueError("periodic_response: pin clearance > 0 (the clearance joint is not linearised)")
    omega, H = float(p.omega0), int(n_harmonics)
    N = n_samples or 8 * H
    fA, keep, x0 = _linearisation(p)
    e = _angles()
    u0 = np.zeros(NU) if base_u is None else np.array(base_u, float)
    thetas = 2 * np.pi * np.arange(N) / N
    U = np.tile(u0[:, None], (1, N))
    U[0], U[1] = thetas, omega
    n = len(p.clearance)
    for col, th in enumerate(thetas):
        g = gas_force(th)
        if len(g) == 3 and np.ndim(g[0]) == 1:            # (F, dF/dx, x_ref): the gas stiffness too
            U[2:2 + n, col], U[_U_SLOPE:_U_SLOPE + n, col], U[_U_XREF:_U_XREF + n, col] = g
        else:
            U[2:2 + n, col] = g
    f_all, J_all = fA.map(N)(x0[:, None] + e[:, None] * thetas[None, :], U)   # one call for every angle
    m = len(keep)
    A = np.array(J_all.full()).reshape(m, N, m).transpose(1, 0, 2)
    b = np.array(f_all.full()).T - omega * e[keep]
    Af = np.fft.fft(A, axis=0) / N            # A(θ) = Σ_j Af[j] e^{ijθ}
    bf = np.fft.fft(b, axis=0) / N
    Z = np.zeros(((2 * H + 1) * m, (2 * H + 1) * m), complex)
    B = np.zeros((2 * H + 1) * m, complex)
    blk = lambda k: slice((k + H) * m, (k + H + 1) * m)
    for k in range(-H, H + 1):
        Z[blk(k), blk(k)] += 1j * k * omega * np.eye(m)
        B[blk(k)] = bf[k % N]
        for j in range(-H, H + 1):
            if -H <= k - j <= H and abs(j) < N // 2:
                Z[blk(k), blk(k - j)] -= Af[j % N]
    X = np.linalg.solve(Z, B)
    out = np.array([X[blk(k)] * (1.0 if k == 0 else 2.0) for k in range(H + 1)])
    return {"X": out, "states": keep, "omega": omega}


def crank_end_torque_orders(p: CrankTrainParams, response: dict) -> np.ndarray:
    """The crank-end torque [N·m] of a :func:`periodic_response` by order 0 … H: the
    coupling's (k_c, c_c between hub_m and hub_c) less J_hub_crank·θ̈ of hub_c."""
    X, st, omega = response["X"], list(response["states"]), response["omega"]
    col = lambda i: X[:, st.index(i)] if i in st else np.zeros(len(X), complex)
    k = np.arange(len(X))
    twist = col(idx_angle(0)) - col(idx_angle(1))
    rate = col(idx_speed(0)) - col(idx_speed(1))
    return p.k_coupling * twist + p.c_coupling * rate - p.J_hub_crank * 1j * k * omega * col(idx_speed(1))


_LIN_FILM: dict = {}


def linear_film_inputs(bearings, omega: float) -> np.ndarray:
    """The input vector with every bearing port on its linear film, for
    :func:`periodic_response`.

    The OilFilmBearing FMU's linear mode, F = (0, W_static) − K(q − q_eq) − C·q̇ about its
    finite-bearing equilibrium q_eq at W_static and omega_nominal, written about the
    centred journal (the film's reference state 0): (Fx, Fy) = (0, W_static) + K·q_eq.

    Parameters
    ----------
    bearings : sequence of dict
        One per bearing port: ``L``, ``D``, ``c`` [m], ``mu`` [Pa·s], ``W_static`` [N],
        ``omega_nominal`` [rad/s].
    omega : float
        The frame's reference speed [rad/s] (the running speed).

    Returns
    -------
    ndarray, shape (NU,)
        Films and frame reference set, everything else 0.

    Raises
    ------
    ValueError
        Not one bearing per port, or the equilibrium outside the tables.
    """
    from .. import bearing_tables as bt
    from .layout import _U_FRAME, BEARING_PORTS, N_JOURNALS, N_THROWS

    if len(bearings) != N_JOURNALS:
        raise ValueError(f"{len(bearings)} bearings for {N_JOURNALS} bearing ports")
    if "equilibrium" not in _LIN_FILM:                # the tables' interpolants: seconds to build
        _LIN_FILM["equilibrium"] = bt.casadi_functions(bt.get_tables())["equilibrium"]
    eq = _LIN_FILM["equilibrium"]
    u = np.zeros(NU)
    nb = len(BEARING_PORTS)
    for j, b in enumerate(bearings):
        _, _, x0, y0, K, C, status = eq(b["W_static"], b["omega_nominal"], [b["L"], b["D"], b["c"], b["mu"]])
        if int(status) != 0:
            raise ValueError(f"bearing {j + 1}: its equilibrium lies outside the film tables (status {int(status)})")
        K, C = np.asarray(K, float).ravel(), np.asarray(C, float).ravel()
        b0 = 2 + N_THROWS + nb * j
        u[b0:b0 + 2] = np.array([0.0, b["W_static"]]) + K.reshape(2, 2) @ np.array([float(x0), float(y0)])
        u[b0 + 2:b0 + 6], u[b0 + 6:b0 + 10] = K, C
    u[_U_FRAME + 1] = omega
    return u


def indicator_gas_force(p: CrankTrainParams, cycle):
    """The indicator cycle's gas forces along the rigid rotation, θ → (F_gas_i [N],
    dF_gas_i/dx_i [N/m], x_i [m]) per throw, as the GasForce FMU feeds the crank train
    (its slope enters the linearisation: the gas stiffness moves the 2× crank-end torque
    of the default train by 7 %). Each cylinder's own crank angle is
    θ_i = θ + crank_phase_i − cylinder_angle_i, the ideal slider-crank's piston position
    x_i = r cos θ_i + √(l² − r² sin² θ_i) − (l − r) (stroke at θ_i = 0).

    Parameters
    ----------
    p : CrankTrainParams
        Crank radius, conrod length, phases.
    cycle : gas_force.IndicatorCycle
        One cylinder per throw.
    """
    off = np.radians(np.asarray(p.crank_phase_deg, float) - np.asarray(p.cylinder_angle_deg, float))

    def forces(theta):
        th = theta + off
        x = p.r * np.cos(th) + np.sqrt(p.l ** 2 - (p.r * np.sin(th)) ** 2) - (p.l - p.r)
        F, _, _, slope = cycle.force_slope_scalar(list(th), list(x))
        return np.asarray(F, float), np.asarray(slope, float), x
    return forces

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
itself (a second-order effect at these amplitudes) and the gas forces' dependence on the
vibration (their stiffness dF/dx: by estimate κ·p·A/L ≈ 2.6e5 N/m, ≈ 500 N·m/rad at the
crank radius, against the coupling's 10⁶).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .layout import IDX_TAU, N_CHAIN, NU, NX, idx_angle, idx_speed
from .params import CrankTrainParams


def _angles() -> np.ndarray:
    e = np.zeros(NX)
    e[[idx_angle(k) for k in range(N_CHAIN)]] = 1.0
    return e


def _dynamic_states(A) -> list:
    """The states whose rate depends on the states kept (pruned until none is left whose
    row is zero: inert slots, constants, the step time)."""
    keep = [k for k in range(NX) if k != IDX_TAU]
    while True:
        sub = A[:, keep][:, :, keep]
        alive = [k for n, k in enumerate(keep) if np.any(sub[:, n, :])]
        if alive == keep:
            return keep
        keep = alive


def periodic_response(p: CrankTrainParams, gas_force, base_u=None, n_harmonics: int = 14,
                      n_samples: int | None = None, library=None) -> dict:
    """The crank train's steady periodic response at p.omega0, linearised along its rigid
    rotation (module doc).

    Parameters
    ----------
    p : CrankTrainParams
        The train; ``omega0`` [rad/s] the running speed; pins must be ideal (clearance 0).
    gas_force : callable
        ``gas_force(theta) -> sequence`` of the throws' gas forces [N] at crank angle
        θ [rad] (the co-simulation's ``F_gas_i`` as a function of the frame angle).
    base_u : array_like, optional
        The input vector's other entries (films, references); None: zeros.
    n_harmonics : int
        H, the highest harmonic solved for.
    n_samples : int, optional
        Angles per revolution of the Fourier coefficients (default 8H).
    library : optional
        Passed to :class:`~.stepper.CrankTrain`.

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
    from .stepper import CrankTrain

    if any(c > 0 for c in p.clearance):
        raise ValueError("periodic_response: pin clearance > 0 (the clearance joint is not linearised)")
    omega, H = float(p.omega0), int(n_harmonics)
    N = n_samples or 8 * H
    model = CrankTrain(p, library=library)
    xs, us = ca.SX.sym("x", NX), ca.SX.sym("u", NU)
    rhs = model.f(xs, us, model.pvec)
    fA = ca.Function("fA", [xs, us], [rhs, ca.jacobian(rhs, xs)])
    x0, e = np.asarray(model.x, float).copy(), _angles()
    x0[IDX_TAU] = 0.0
    u = np.zeros(NU) if base_u is None else np.array(base_u, float)
    thetas = 2 * np.pi * np.arange(N) / N
    A = np.zeros((N, NX, NX))
    b = np.zeros((N, NX))
    for n, th in enumerate(thetas):
        u[0], u[1] = th, omega
        u[2:2 + len(p.clearance)] = gas_force(th)
        f, J = fA(x0 + th * e, u)
        A[n] = np.asarray(J)
        b[n] = np.asarray(f).ravel() - omega * e
    keep = _dynamic_states(A)
    A, b = A[:, keep][:, :, keep], b[:, keep]
    Af = np.fft.fft(A, axis=0) / N            # A(θ) = Σ_j Af[j] e^{ijθ}
    bf = np.fft.fft(b, axis=0) / N
    m = len(keep)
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
    eq = bt.casadi_functions(bt.get_tables())["equilibrium"]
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

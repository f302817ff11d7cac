"""The FE body's implicit–explicit substep: the films' damping implicit, the rest explicit.

On nonlinear films the journals' damping is the stiffest term of the spinning FE body:
C up to 2.3e7 N·s/m on a journal's apparent mass of 9–17 kg gives |λ| ≈ 2e6 1/s, and
classical RK4 would need 50–120 substeps per 1e-4 s for it alone. Here the state
derivative is split, in each substep, as f(x) = N(x) + L·(x − x_n): L = −M_J·C_J·E, the
films' damping on the journals' rates (:func:`.model_body._film_damping_block`), frozen at
the substep's start x_n, is taken implicitly, N = f − L·(x − x_n) explicitly, by the
additive Runge–Kutta method ARK4(3)6L[2]SA of Kennedy & Carpenter (Appl. Numer. Math. 44
(2003) 139–181): fourth order, six stages, an L-stable stiffly accurate ESDIRK part (γ =
1/4) and an explicit part whose stability region holds the left half-disc of radius 3.68.

L acts on the journals' rates only, so each implicit stage solves a system of N_LAT
unknowns: with s = E·(Y − x_n), (I + hγ·F·C_J)·s = E·r, F = E·M_J the journals' block of
the mass matrix's inverse (Woodbury); W = (I + hγFC_J)⁻¹ is formed once per substep
(CasADi's symbolic QR solve) and applied in every stage.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .layout import FE_LAYOUT

N_LAT = FE_LAYOUT.N_LAT     # the FE body's journal coordinates (it has the default geometry only)

#: ARK4(3)6L[2]SA (Kennedy & Carpenter 2003): explicit and implicit
#: coefficients a_ij, the common weights b; c (abscissae) is the rows' sums of either
GAMMA = 0.25
A_EXPLICIT = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [13861.0 / 62500.0, 6889.0 / 62500.0, 0.0, 0.0, 0.0, 0.0],
    [-116923316275.0 / 2393684061468.0, -2731218467317.0 / 15368042101831.0,
     9408046702089.0 / 11113171139209.0, 0.0, 0.0, 0.0],
    [-451086348788.0 / 2902428689909.0, -2682348792572.0 / 7519795681897.0,
     12662868775082.0 / 11960479115383.0, 3355817975965.0 / 11060851509271.0, 0.0, 0.0],
    [647845179188.0 / 3216320057751.0, 73281519250.0 / 8382639484533.0,
     552539513391.0 / 3454668386233.0, 3354512671639.0 / 8306763924573.0, 4040.0 / 17871.0, 0.0]])
A_IMPLICIT = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.25, 0.25, 0.0, 0.0, 0.0, 0.0],
    [8611.0 / 62500.0, -1743.0 / 31250.0, 0.25, 0.0, 0.0, 0.0],
    [5012029.0 / 34652500.0, -654441.0 / 2922500.0, 174375.0 / 388108.0, 0.25, 0.0, 0.0],
    [15267082809.0 / 155376265600.0, -71443401.0 / 120774400.0, 730878875.0 / 902184768.0,
     2285395.0 / 8070912.0, 0.25, 0.0],
    [82889.0 / 524892.0, 0.0, 15625.0 / 83664.0, 69875.0 / 102672.0, -2260.0 / 8211.0, 0.25]])
WEIGHTS = A_IMPLICIT[-1].copy()

#: h·λ_explicit ≤ IMEX_H_LAMBDA: the explicit part's left half-disc (radius 3.683 with the
#: implicit part idle, larger with it damping; tests/test_imex) with the margin FE_H_LAMBDA
#: keeps to RK4's 2.6157
IMEX_H_LAMBDA = 3.6

#: an IMEX substep's cost in RK4 substeps (six state derivatives, the journals' columns of
#: the mass matrix's inverse and the N_LAT solves against four derivatives): measured 1.92
#: (a loaded machine) and 2.07 (a quiet one) on the FE body's generated C (127 k
#: instructions against 70 k), 2000 substeps side by side; near a tie either is as cheap
IMEX_COST = 1.9


def stage_matrix_function():
    """CasADi function (F, C, hγ) → W = (I + hγ·F·C)⁻¹ (N_LAT × N_LAT), by CasADi's
    symbolic QR solve (no pivoting needed)."""
    F, C, hg = ca.SX.sym("F", N_LAT, N_LAT), ca.SX.sym("C", N_LAT, N_LAT), ca.SX.sym("hg")
    W = ca.solve(ca.SX.eye(N_LAT) + hg * ca.mtimes(F, C), ca.SX.eye(N_LAT))
    return ca.Function("ctb_imex_w", [F, C, hg], [W], ["F", "C", "hg"], ["W"])


def imex_substep(rhs, damping, stage_matrix, rates, X, U, P, h):
    """One ARK4(3)6L[2]SA substep of ẋ = f(x) with the films' damping implicit.

    Parameters
    ----------
    rhs : casadi.Function
        f(x, u, p) → ẋ.
    damping : casadi.Function
        (x, u, p) → (ẋ, M_J, C_J): f and the films' damping block at x
        (:func:`.model_body._film_damping_block`).
    stage_matrix : casadi.Function
        :func:`stage_matrix_function`.
    rates : list of int
        The state slots of the journals' rates (E), N_LAT of them.
    X, U, P, h : casadi.SX or casadi.MX
        State at the substep's start, inputs, parameter vector, substep [s].

    Returns
    -------
    (casadi.SX, casadi.SX) or (casadi.MX, casadi.MX)
        The state after the substep (before the impact-velocity update) and f(X).
    """
    f1, M, C = damping(X, U, P)
    hg = h * GAMMA
    W = stage_matrix(M[rates, :], C, hg)
    B = -ca.mtimes(M, C)
    fs, gs = [f1], [0.0 * f1]
    for i in range(1, len(WEIGHTS)):
        r = 0
        for j in range(i):
            aE, aI = float(A_EXPLICIT[i, j]), float(A_IMPLICIT[i, j])
            r = r + (aE * (fs[j] - gs[j]) + aI * gs[j])
        r = h * r
        g = ca.mtimes(B, ca.mtimes(W, r[rates]))
        fs.append(rhs(X + r + hg * g, U, P))
        gs.append(g)
    Xn = X + h * sum(float(b) * fj for b, fj in zip(WEIGHTS, fs))
    return Xn, f1

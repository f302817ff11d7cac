"""OilFilmBearing FMU definition: ports, parameters and the CasADi model functions.

Physics: cosimshaft.physics.reynolds_sor / reynolds_perturbation / bearing_tables (finite
bearing, half-step finite differences + SOR, Reynolds boundary conditions; tables code-
generated as CasADi B-spline interpolants) and cosimshaft.physics.bearing_short
(infinitely-short bearing, π-film), selected by the String parameter ``method``
(``fd`` default, ``short``).
Bearing frame: x horizontal along the cylinder axis, y vertical up (gravity -y), shaft
spin ω counter-clockwise from +x to +y; (x, y) is the journal centre relative to the
bearing centre; Fx, Fy are the film force ON the journal; ΔF = -K·Δq - C·Δq̇.

Modes (String parameter ``mode``):
* ``linear``: at initialisation the static equilibrium (ε0, attitude0 -> x0, y0) for
  W_static at omega_nominal and the 8 coefficients there (fd: perturbation equations,
  eqs. 20-22, interpolated in the (L/D, ε) table; short: closed form); during the run
  F = (0, W_static) - K (q - q0) - C v with constant K, C (the paper's SBC treatment);
  the ``omega`` input is not used. Driven past ε = 0.9 it logs a warning (fmi2Warning,
  once, with ε; the largest ε at fmi2Terminate): the linearisation no longer holds.
* ``nonlinear``: the film force at the current (x, y, vx, vy, omega) and its local
  linearisation as K, C (what the crank train needs for the implicit coupling); fd: the
  tabulated Reynolds-BC force over (L/D, ε, ψ); short: the closed form. A journal at or
  beyond the clearance does not fail: the force is evaluated at the table edge
  (ε = 0.97 fd, 0.99 short), h_min ≤ 0 and ``rub`` = 1 report the contact (the crank
  train carries the rub-impact).

Default W_static = 1344 N: the load at which the finite-bearing solution (60×40 grid)
puts the bearing of the paper's Table 2 (L 48.2 mm, D 89 mm, c 0.10 mm, η 0.018 Pa·s,
1486 rpm) at the table's operating point ε = 0.6 (short-bearing theory: 1776 N). The
crankshaft's own loads are not in the paper.

``build_fmu(out_dir)`` builds ``OilFilmBearing.fmu`` (the tables come from the
cache under build/tables, built there on first use).
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca

from cosimshaft.fmubuild.native import NativeModel, Variable, build_native_fmu, warning_status
from cosimshaft.physics import bearing_short as bs
from cosimshaft.physics import bearing_tables as bt

IDENTIFIER = "OilFilmBearing"
MODES = ("linear", "nonlinear")
METHODS = ("fd", "short")
#: interpolation of the tables: B-splines (measured: equilibrium force 0.001 % vs 1 %,
#: coefficients 0.1 % vs 1.4 %, random states median 0.02 % vs 0.4 % for linear)
INTERP = "bspline"
EPS_MAX = 0.99          # short method: beyond, the force is held at the edge
WARNINGS = ((f"linear film driven past eps = {bs.LINEAR_VALID_EPS:g}, outside its linearisation "
             "about W_static (use mode = nonlinear)", "eps"),)
DEFAULTS = bs.FILM_DEFAULTS


def messages(tables: bt.Tables) -> tuple[str, ...]:
    return (
        "parameters c, D: the radial clearance c must be smaller than the bore radius D/2",
        f"parameters W_static, c, L, D, mu, omega_nominal (method short): the static equilibrium "
        f"eccentricity ratio exceeds {EPS_MAX} (load too large for this bearing)",
        f"parameters L, D (method fd): L/D is outside the tables [{tables.ld[0]:g}, {tables.ld[-1]:g}] "
        f"(use method short or rebuild the tables for this L/D)",
        f"parameters W_static, c, L, D, mu, omega_nominal (method fd): the static equilibrium "
        f"eccentricity ratio exceeds the table's {tables.eps_coef[-1]:g} (load too large for this bearing)",
    )


_FRAME = " (bearing frame: x horizontal along the cylinder axis, y vertical up)"
def _default_point(fd: dict):
    """(eps, attitude, x0, y0, K, C) of the default parameters with method fd, from the
    same CasADi look-up the FMU runs (start values consistent with the initialisation)."""
    import numpy as np
    d = DEFAULTS
    out = fd["equilibrium"](d["W_static"], d["omega_nominal"], [d["L"], d["D"], d["c"], d["mu"]])
    eps, att, x0, y0 = (float(v) for v in out[:4])
    return eps, att, x0, y0, np.array(out[4]).reshape(2, 2), np.array(out[5]).reshape(2, 2)


def variables(fd: dict) -> list[Variable]:
    eps0, att0, x0, y0, K0, C0 = _default_point(fd)
    P, I, O = "parameter", "input", "output"
    d = DEFAULTS
    v = [
        Variable("L", P, d["L"], "bearing land length", "m", "mm", 1e-4, 10.0),
        Variable("D", P, d["D"], "bearing bore diameter", "m", "mm", 1e-3, 10.0),
        Variable("c", P, d["c"], "radial clearance (bore radius - journal radius)", "m", "um", 1e-7, 1e-2),
        Variable("mu", P, d["mu"], "dynamic viscosity of the oil", "Pa.s", "mPa.s", 1e-6, 10.0),
        Variable("W_static", P, d["W_static"], "static load carried, acting on the journal in -y "
                 "(linear mode: sets the equilibrium)", "N", "kN", 0.0, 1e8),
        Variable("omega_nominal", P, d["omega_nominal"], "journal speed of the linearisation "
                 "(linear mode)", "rad/s", "rpm", 1e-3, 1e5),
        Variable("mode", P, "linear", "linear: K, C about the static equilibrium; nonlinear: "
                 "film force at the current state", choices=MODES),
        Variable("method", P, "fd", "fd: finite bearing (FD + SOR, Reynolds boundary conditions, "
                 "tabulated over L/D, eps, psi); short: infinitely-short bearing closed form",
                 choices=METHODS),
        Variable("x", I, x0, "journal centre x relative to the bearing centre" + _FRAME
                 + "; start = default equilibrium", "m", "um", -1.0, 1.0),
        Variable("y", I, y0, "journal centre y relative to the bearing centre" + _FRAME
                 + "; start = default equilibrium", "m", "um", -1.0, 1.0),
        Variable("vx", I, 0.0, "journal centre velocity x" + _FRAME, "m/s", None, -1e3, 1e3),
        Variable("vy", I, 0.0, "journal centre velocity y" + _FRAME, "m/s", None, -1e3, 1e3),
        Variable("omega", I, d["omega_nominal"], "journal spin speed, positive from +x to +y "
                 "(nonlinear mode)", "rad/s", "rpm", -1e5, 1e5),
        Variable("Fx", O, 0.0, "film force on the journal, x" + _FRAME, "N", "kN"),
        Variable("Fy", O, d["W_static"], "film force on the journal, y" + _FRAME, "N", "kN"),
    ]
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
        ij = "xy"[i] + "xy"[j]
        v.append(Variable("K" + ij, O, float(K0[i, j]), f"film stiffness K{ij}, dF{ij[0]} = "
                          f"-K{ij} d{ij[1]}" + _FRAME, "N/m", "N/um"))
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
        ij = "xy"[i] + "xy"[j]
        v.append(Variable("C" + ij, O, float(C0[i, j]), f"film damping C{ij}, dF{ij[0]} = "
                          f"-C{ij} dv{ij[1]}" + _FRAME, "N.s/m"))
    v += [
        Variable("eps", O, eps0, "eccentricity ratio |(x, y)|/c", None, None),
        Variable("attitude", O, att0, "attitude angle: line of centres from the -y load "
                 "line, positive in the direction of rotation", "rad", "deg"),
        Variable("h_min", O, d["c"] * (1 - eps0), "minimum film thickness c - |(x, y)| "
                 "(negative: journal beyond the clearance)", "m", "um"),
        Variable("rub", O, 0.0, "1 when the journal is at or beyond the clearance (h_min <= 0), "
                 "else 0", None, None),
    ]
    return v


def functions(model: NativeModel, fd: dict) -> tuple[ca.Function, ca.Function]:
    """init(P) -> (S, status), output(P, S, U, t) -> (Y, status) with
    P = (L, D, c, mu, W_static, omega_nominal, mode index, method index),
    U = (x, y, vx, vy, omega), S = (x0, y0, F0x, F0y, K[4], C[4])."""
    assert model.param_names() == ["L", "D", "c", "mu", "W_static", "omega_nominal", "mode", "method"]
    assert model.input_names() == ["x", "y", "vx", "vy", "omega"]
    fs = bs.casadi_functions()
    P = ca.MX.sym("P", 8)
    geo = P[0:4]
    c, D, W, om_n, mode, method = P[2], P[1], P[4], P[5], P[6], P[7]
    linear, short = mode == 0, method == 1
    # short-bearing equilibrium
    e_s, _, x_s, y_s, Kb, Cb, W_eff = fs["equilibrium"](W, om_n, geo)
    S_short = ca.vertcat(x_s, y_s, 0.0, W, Kb * W_eff / c, Cb * W_eff / (c * om_n))
    st_short = ca.if_else(ca.logic_and(linear, e_s > EPS_MAX), 2, 0)
    # finite-bearing equilibrium from the tables
    _, _, x_f, y_f, K_f, C_f, st_f = fd["equilibrium"](W, om_n, geo)
    S_fd = ca.vertcat(x_f, y_f, 0.0, W, K_f, C_f)
    st_fd = ca.if_else(st_f == 1, 3, ca.if_else(ca.logic_and(linear, st_f == 2), 4, 0))
    S = ca.if_else(short, S_short, S_fd, True)
    st_init = ca.if_else(c >= 0.5 * D, 1, ca.if_else(short, st_short, st_fd))
    init = ca.Function("init", [P], [S, st_init])

    Ss = ca.MX.sym("S", 12)
    U = ca.MX.sym("U", 5)
    t = ca.MX.sym("t")
    q, v = U[0:2], U[2:4]
    Kl = ca.reshape(Ss[4:8], 2, 2).T   # stored row-major
    Cl = ca.reshape(Ss[8:12], 2, 2).T
    Y_lin = ca.vertcat(Ss[2:4] - ca.mtimes(Kl, q - Ss[0:2]) - ca.mtimes(Cl, v), Ss[4:12])
    e = ca.sqrt(U[0] ** 2 + U[1] ** 2)
    # short: evaluate at a clamped position (the fd look-up clamps ε itself)
    scale = ca.fmin(1.0, EPS_MAX * c / ca.fmax(e, 1e-300))
    F_s, K_s, C_s = fs["force_jac"](ca.vertcat(U[0] * scale, U[1] * scale, v), U[4], geo)
    F_f, K_f2, C_f2 = fd["force_jac"](ca.vertcat(q, v), U[4], geo)
    Y_nl = ca.if_else(short, ca.vertcat(F_s, K_s, C_s), ca.vertcat(F_f, K_f2, C_f2), True)
    Y = ca.vertcat(ca.if_else(linear, Y_lin, Y_nl, True), e / c, ca.atan2(U[0], -U[1]), c - e,
                   ca.if_else(e >= c, 1.0, 0.0))
    status = ca.if_else(ca.logic_and(linear, e / c > bs.LINEAR_VALID_EPS), warning_status(0), 0.0 * t)
    output = ca.Function("output", [P, Ss, U, t], [Y, status])
    return init, output


def make_model(tables: bt.Tables | None = None) -> NativeModel:
    tables = tables or bt.get_tables()
    fd = bt.casadi_functions(tables, INTERP)
    m = NativeModel(
        identifier=IDENTIFIER,
        description="Oil-film journal bearing: finite bearing (half-step FD + SOR, Reynolds "
                    "boundary conditions, perturbation coefficients, B-spline tables) or "
                    "infinitely-short theory; film force on the journal and dynamic coefficients "
                    "(dF = -K dq - C dv)" + _FRAME,
        variables=variables(fd), init=None, output=None, messages=messages(tables), warnings=WARNINGS,
        default_experiment=(0.0, 1.0, 1e-3))
    m.init, m.output = functions(m, fd)
    return m


def build_fmu(out_dir: Path) -> Path:
    """Build ``<out_dir>/OilFilmBearing.fmu`` and return its path."""
    return build_native_fmu(make_model(), Path(out_dir))



if __name__ == "__main__":  # pragma: no cover
    import sys
    print(build_fmu(Path(sys.argv[1] if len(sys.argv) > 1 else "build/fmus")))

"""OilFilmBearing FMU definition: ports, parameters and the CasADi model functions.

Physics: cosimshaft.physics.bearing_short (infinitely-short journal bearing, π-film).
Bearing frame: x horizontal along the cylinder axis, y vertical up (gravity -y), shaft
spin ω counter-clockwise from +x to +y; (x, y) is the journal centre relative to the
bearing centre; Fx, Fy are the film force ON the journal; ΔF = -K·Δq - C·Δq̇.

Modes (String parameter ``mode``):
* ``linear``: at initialisation the static equilibrium (ε0, attitude0 -> x0, y0) for
  W_static at omega_nominal and the 8 coefficients there; during the run
  F = (0, W_static) - K (q - q0) - C v with constant K, C (the paper's SBC treatment);
  the ``omega`` input is not used.
* ``nonlinear``: the short-bearing film force at the current (x, y, vx, vy, omega) and
  its local linearisation as K, C (what the crank train needs for the implicit coupling).
  Replaced later by the FD/SOR tables behind the same ports.

Default W_static = 1776 N: the load at which short-bearing theory puts the bearing of
the paper's Table 2 (L 48.2 mm, D 89 mm, c 0.10 mm, η 0.018 Pa·s, 1486 rpm) at the
table's operating point ε = 0.6. The crankshaft's own loads are not in the paper.

``build_bearing_fmu(out_dir)`` builds ``OilFilmBearing.fmu``.
"""
from __future__ import annotations

from pathlib import Path

import casadi as ca

from cosimshaft.fmubuild.native import NativeModel, Variable, build_native_fmu
from cosimshaft.physics import bearing_short as bs

IDENTIFIER = "OilFilmBearing"
MODES = ("linear", "nonlinear")
EPS_MAX = 0.99          # beyond: the film force is not trusted (rub, handled by the crank train)
DEFAULTS = dict(L=0.0482, D=0.089, c=0.10e-3, mu=0.018, W_static=1776.0, omega_nominal=155.6)

MESSAGES = (
    "parameters c, D: the radial clearance c must be smaller than the bore radius D/2",
    f"parameters W_static, c, L, D, mu, omega_nominal: the static equilibrium eccentricity "
    f"ratio exceeds {EPS_MAX} (load too large for this bearing)",
    f"inputs x, y: eccentricity ratio sqrt(x^2 + y^2)/c >= {EPS_MAX}, the film force is "
    f"undefined (journal touches the bearing)",
)

_FRAME = " (bearing frame: x horizontal along the cylinder axis, y vertical up)"


def variables() -> list[Variable]:
    eq = bs.equilibrium(DEFAULTS["W_static"], DEFAULTS["L"], DEFAULTS["D"], DEFAULTS["c"],
                        DEFAULTS["mu"], DEFAULTS["omega_nominal"])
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
                 "short-bearing film force at the current state", choices=MODES),
        Variable("x", I, eq.x, "journal centre x relative to the bearing centre" + _FRAME
                 + "; start = default equilibrium", "m", "um", -1.0, 1.0),
        Variable("y", I, eq.y, "journal centre y relative to the bearing centre" + _FRAME
                 + "; start = default equilibrium", "m", "um", -1.0, 1.0),
        Variable("vx", I, 0.0, "journal centre velocity x" + _FRAME, "m/s", None, -1e3, 1e3),
        Variable("vy", I, 0.0, "journal centre velocity y" + _FRAME, "m/s", None, -1e3, 1e3),
        Variable("omega", I, d["omega_nominal"], "journal spin speed, positive from +x to +y "
                 "(nonlinear mode)", "rad/s", "rpm", -1e5, 1e5),
        Variable("Fx", O, 0.0, "film force on the journal, x" + _FRAME, "N", "kN"),
        Variable("Fy", O, d["W_static"], "film force on the journal, y" + _FRAME, "N", "kN"),
    ]
    K0, C0 = bs.dynamic_coefficients(d["W_static"], d["L"], d["D"], d["c"], d["mu"], d["omega_nominal"])
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
        ij = "xy"[i] + "xy"[j]
        v.append(Variable("K" + ij, O, float(K0[i, j]), f"film stiffness K{ij}, dF{ij[0]} = "
                          f"-K{ij} d{ij[1]}" + _FRAME, "N/m", "N/um"))
    for i, j in ((0, 0), (0, 1), (1, 0), (1, 1)):
        ij = "xy"[i] + "xy"[j]
        v.append(Variable("C" + ij, O, float(C0[i, j]), f"film damping C{ij}, dF{ij[0]} = "
                          f"-C{ij} dv{ij[1]}" + _FRAME, "N.s/m"))
    v += [
        Variable("eps", O, eq.eps, "eccentricity ratio |(x, y)|/c", None, None),
        Variable("attitude", O, eq.attitude, "attitude angle: line of centres from the -y load "
                 "line, positive in the direction of rotation", "rad", "deg"),
        Variable("h_min", O, d["c"] * (1 - eq.eps), "minimum film thickness c - |(x, y)| "
                 "(negative: journal beyond the clearance)", "m", "um"),
    ]
    return v


def functions(model: NativeModel) -> tuple[ca.Function, ca.Function]:
    """init(P) -> (S, status), output(P, S, U, t) -> (Y, status) with
    P = (L, D, c, mu, W_static, omega_nominal, mode index), U = (x, y, vx, vy, omega),
    S = (x0, y0, F0x, F0y, K[4], C[4])."""
    assert model.param_names() == ["L", "D", "c", "mu", "W_static", "omega_nominal", "mode"]
    assert model.input_names() == ["x", "y", "vx", "vy", "omega"]
    f = bs.casadi_functions()
    P = ca.SX.sym("P", 7)
    geo = P[0:4]
    L, D, c, mu, W, om_n, mode = (P[i] for i in range(7))
    eps0, att0, x0, y0, Kb, Cb, W_eff = f["equilibrium"](W, om_n, geo)
    K = Kb * W_eff / c
    C = Cb * W_eff / (c * om_n)
    S = ca.vertcat(x0, y0, 0.0, W, K, C)
    linear = mode == 0
    st_init = ca.if_else(c >= 0.5 * D, 1, ca.if_else(ca.logic_and(linear, eps0 > EPS_MAX), 2, 0))
    init = ca.Function("init", [P], [S, st_init])

    Ss = ca.SX.sym("S", S.numel())
    U = ca.SX.sym("U", 5)
    t = ca.SX.sym("t")
    q = U[0:2]
    v = U[2:4]
    Kl = ca.reshape(Ss[4:8], 2, 2).T   # stored row-major
    Cl = ca.reshape(Ss[8:12], 2, 2).T
    F_lin = Ss[2:4] - ca.mtimes(Kl, q - Ss[0:2]) - ca.mtimes(Cl, v)
    e = ca.sqrt(U[0] ** 2 + U[1] ** 2)
    eps = e / c
    # nonlinear: evaluate at a clamped position so that the (unused) branch stays finite
    # when the status reports eps >= EPS_MAX
    scale = ca.fmin(1.0, EPS_MAX * c / ca.fmax(e, 1e-300))
    F_nl, K_nl, C_nl = f["force_jac"](ca.vertcat(U[0] * scale, U[1] * scale, v), U[4], geo)
    Y_lin = ca.vertcat(F_lin, Ss[4:12])
    Y_nl = ca.vertcat(F_nl, K_nl, C_nl)
    Y = ca.vertcat(ca.if_else(linear, Y_lin, Y_nl), eps, ca.atan2(U[0], -U[1]), c - e)
    st_out = ca.if_else(ca.logic_and(mode == 1, eps >= EPS_MAX), 3, 0)
    output = ca.Function("output", [P, Ss, U, t], [Y, st_out])
    return init, output


def make_model() -> NativeModel:
    m = NativeModel(
        identifier=IDENTIFIER,
        description="Oil-film journal bearing, infinitely-short (Ocvirk) theory with pi-film "
                    "cavitation; film force on the journal and dynamic coefficients "
                    "(dF = -K dq - C dv)" + _FRAME,
        variables=variables(), init=None, output=None, messages=MESSAGES,
        default_experiment=(0.0, 1.0, 1e-3))
    m.init, m.output = functions(m)
    return m


def build_bearing_fmu(out_dir: Path) -> Path:
    """Build ``<out_dir>/OilFilmBearing.fmu`` and return its path."""
    return build_native_fmu(make_model(), Path(out_dir))


if __name__ == "__main__":  # pragma: no cover
    import sys
    print(build_bearing_fmu(Path(sys.argv[1] if len(sys.argv) > 1 else "build/fmus")))

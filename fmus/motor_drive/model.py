"""MotorDrive FMU definition: ports, parameters and the CasADi model functions over the
generic FMI 2.0 wrapper (native C, no Python at run time).

Physics: cosimshaft.physics.motor (the same formulas its numpy MotorDrive runs: Kloss
curve through a first-order lag, the PI speed loop with anti-windup, RK4 with
h ≤ 0.2·tau_em, the parameter rules). Modes (String parameter ``mode``):
``prescribed`` (phi = phi0 + omega_set·(t - t_start), T_em = T_load), ``induction``, ``vfd``.

State S = (phi, omega, T_em, ∫(omega_set − omega) dt, s_k), s_k the Kloss breakdown slip
fixed at initialisation.
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import casadi as ca

from cosimshaft.fmubuild.native import NativeModel, Variable, build_native_fmu, first_violated
from cosimshaft.physics import motor as mo

IDENTIFIER = "MotorDrive"
#: most RK4 substeps of one step (h ≤ 0.2·tau_em): a longer step is refused
MAX_SUBSTEPS = 256
N_STATE = 5


def variables() -> list[Variable]:
    d = mo.MotorParams()
    P, I, O = "parameter", "input", "output"
    return [
        Variable("P_rated", P, d.P_rated, "Rated shaft power", "W", "kW", 0.0, 1e9),
        Variable("rpm_rated", P, d.rpm_rated, "Rated speed (slip at rated load from it)", "rpm", None, 0.0, 1e6),
        Variable("poles", P, d.poles, "Number of poles (even)", None, None, 2, 1000, integer=True),
        Variable("f_grid", P, d.f_grid, "Supply frequency", "Hz", None, 0.0, 1e4),
        Variable("J_rotor", P, d.J_rotor, "Rotor inertia incl. fans and balance ring", "kg.m2", None, 0.0, 1e7),
        Variable("breakdown_ratio", P, d.breakdown_ratio, "Pull-out torque / rated torque (Kloss)", None, None,
                 1.0, 100.0),
        Variable("a_stator", P, d.a_stator, "Kloss stator-resistance term a = R1/R2' (0: simple Kloss)", None,
                 None, 0.0, 100.0),
        Variable("tau_em", P, d.tau_em, "Electromagnetic torque lag time constant", "s", None, 0.0, 1e3),
        Variable("efficiency", P, d.efficiency, "Motor efficiency (P_el from shaft power)", None, None, 0.0, 1.0),
        Variable("rpm_set", P, d.rpm_set, "Set speed in prescribed and vfd modes", "rpm", None, 0.0, 1e6),
        Variable("Kp", P, d.Kp, "VFD speed-loop proportional gain", "N.m.s/rad", None, 0.0, 1e12),
        Variable("Ki", P, d.Ki, "VFD speed-loop integral gain", "N.m/rad", None, 0.0, 1e12),
        Variable("T_max", P, d.T_max, "VFD torque limit", "N.m", "kN.m", 0.0, 1e12),
        Variable("phi0", P, d.phi0, "Initial rotor angle", "rad", "deg", -1e6, 1e6),
        Variable("mode", P, d.mode, f"Drive model: {' | '.join(mo.MODES)}", choices=mo.MODES),
        Variable("T_load", I, 0.0, "Shaft torque demanded by the train at the motor end", "N.m", "kN.m",
                 -1e12, 1e12),
        Variable("phi", O, d.phi0, "Rotor angle (positive in the direction of rotation)", "rad", "deg"),
        Variable("omega", O, d.omega_rated, "Rotor speed", "rad/s", "rpm"),
        Variable("T_em", O, 0.0, "Electromagnetic torque on the rotor", "N.m", "kN.m"),
        Variable("slip", O, 0.0, "Slip 1 - omega/omega_sync"),
        Variable("P_el", O, 0.0, "Electrical input power", "W", "kW"),
    ]


def _params(P, names) -> SimpleNamespace:
    """MotorParams' attributes (the parameter vector's symbols) and derived quantities."""
    p = SimpleNamespace(**{n: P[k] for k, n in enumerate(names)})
    mo.derived(p)
    return p


def messages(checks) -> tuple[str, ...]:
    return tuple(f"parameter {name}: {problem}" for _, name, problem in checks) + (
        f"step size: more than {MAX_SUBSTEPS} RK4 substeps of 0.2 tau_em (take a shorter step or a "
        "larger tau_em)",)


def _init(P, p, mode, checks):
    status = first_violated(checks)
    induction = mode == 1
    s_k = ca.if_else(induction, mo.breakdown_slip_bisection(ca, p.s_rated, p.breakdown_ratio, p.a_stator), 1.0)
    S0 = ca.vertcat(p.phi0, ca.if_else(induction, p.omega_rated, mo.set_speed(p)),
                    ca.if_else(induction, p.T_rated, 0.0), 0.0, s_k)
    return ca.Function("init", [P], [S0, status])


def _update(P, p, mode, n_checks):
    S, U, t, dt = ca.MX.sym("S", N_STATE), ca.MX.sym("U", 1), ca.MX.sym("t"), ca.MX.sym("dt")
    c = ca.vertcat(*mo.coefficient_vector(p, mode, S[4]))
    T_load = U[0]
    n = mo.substeps(ca, dt, p.tau_em)
    # the substeps as a loop in C (CasADi fold): state (x, k), the RK4 step taken while
    # k < n; unrolled, 256 substeps were 1.5 MB of C
    xk, aux = ca.MX.sym("xk", 5), ca.MX.sym("aux", 3 + len(mo.COEFFICIENTS))
    x, k, T_s, h_s, n_s, c_s = xk[0:4], xk[4], aux[0], aux[1], aux[2], aux[3:]
    substep = ca.Function("substep", [xk, aux], [ca.vertcat(
        ca.if_else(k < n_s, mo.rk4_step(ca, x, T_s, c_s, h_s), x, True), k + 1)])
    loop = substep.fold(MAX_SUBSTEPS)
    x = loop(ca.vertcat(S[0:4], 0.0), ca.repmat(ca.vertcat(T_load, dt / n, n, c), 1, MAX_SUBSTEPS))[0:4]
    prescribed = ca.vertcat(S[0] + c[1] * dt, c[1], T_load, S[3])     # independent of the start time
    S_next = ca.vertcat(ca.if_else(mode == 0, prescribed, x, True), S[4])
    status = ca.if_else(ca.logic_and(mode != 0, n > MAX_SUBSTEPS), n_checks + 1, 0)
    return ca.Function("update", [P, S, U, t, dt], [S_next, status])


def _output(P, p):
    S, U, t = ca.MX.sym("S", N_STATE), ca.MX.sym("U", 1), ca.MX.sym("t")
    Y = ca.vertcat(S[0], S[1], S[2], mo.slip(S[1], p.omega_sync),
                   mo.electrical_power(ca, S[2], S[1], p.efficiency))
    return ca.Function("output", [P, S, U, t], [Y, 0.0 * t])


def make_model() -> NativeModel:
    m = NativeModel(
        identifier=IDENTIFIER,
        description=("Motor drive of a reciprocating-compressor train: prescribed speed, "
                     "induction motor (Kloss + first-order lag) or VFD speed loop"),
        variables=variables(), init=None, output=None, default_experiment=(0.0, 0.5, 1e-4))
    names = m.param_names()
    assert names[-1] == "mode" and m.input_names() == ["T_load"]
    P = ca.MX.sym("P", len(names))
    p, mode = _params(P, names), P[len(names) - 1]
    checks = mo.parameter_checks(ca, p, mode)
    m.init, m.update, m.output = _init(P, p, mode, checks), _update(P, p, mode, len(checks)), _output(P, p)
    m.messages = messages(checks)
    return m


def build_fmu(out_dir: Path) -> Path:
    """Build ``<out_dir>/MotorDrive.fmu`` and return its path."""
    return build_native_fmu(make_model(), Path(out_dir))

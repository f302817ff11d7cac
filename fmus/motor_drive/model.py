"""MotorDrive FMU definition: ports, parameters and the CasADi model functions over the
generic FMI 2.0 wrapper (native C, no Python at run time).

Physics: cosimshaft.physics.motor and .induction_dq (the same formulas its numpy
MotorDrive runs: Kloss curve through a first-order lag, the PI speed loop with
anti-windup, RK4 with h ≤ 0.2·tau_em; the dq model's flux linkages with h·ω_s ≤ 0.05;
the parameter rules). Modes (String parameter ``mode``): ``prescribed``
(phi = phi0 + omega_set·(t - t_start), T_em = T_load), ``induction``, ``vfd``,
``induction-dq``.

State S = (phi, omega, T_em, ∫(omega_set − omega) dt, s_k, ψ_sα, ψ_sβ, ψ_rα, ψ_rβ, stepped),
s_k the Kloss breakdown slip fixed at initialisation, ψ the dq model's flux linkages
(set at the first step, at its time: the supply's phase is absolute time).
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import casadi as ca

from cosimshaft.fmubuild.native import NativeModel, Variable, build_native_fmu, first_violated
from cosimshaft.physics import induction_dq as dq
from cosimshaft.physics import motor as mo

IDENTIFIER = "MotorDrive"
#: most RK4 substeps of one step (h ≤ 0.2·tau_em): a longer step is refused
MAX_SUBSTEPS = 256
N_STATE = 10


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
        Variable("ramp_time", P, d.ramp_time, "vfd start: the set speed ramps from rpm_initial at t_on to rpm_set "
                 "over this time (0: rpm_set from the start)", "s", None, 0.0, 1e6),
        *[Variable(f"{q}_ripple_{k}", P, getattr(d, f"{q}_ripple_{k}"), text.format(k=k), unit, None, lo, hi)
          for k in range(1, mo.N_RIPPLE + 1)
          for q, text, unit, lo, hi in (("A", "vfd torque ripple harmonic {k}: amplitude", "N.m", -1e9, 1e9),
                                        ("n", "vfd torque ripple harmonic {k}: order of the output frequency "
                                         "(poles/2 x rotor speed)", None, 0.0, 1e4))],
        *dq_variables(d),
        Variable("mode", P, d.mode, f"Drive model: {' | '.join(mo.MODES)}", choices=mo.MODES),
        Variable("fault", P, d.fault, "induction-dq: terminal short circuit from t_fault to t_clear: none | "
                 "3ph (v = 0) | 2ph (lines b and c shorted: v_beta = 0)", choices=dq.FAULTS),
        Variable("T_load", I, 0.0, "Shaft torque demanded by the train at the motor end", "N.m", "kN.m",
                 -1e12, 1e12),
        Variable("phi", O, d.phi0, "Rotor angle (positive in the direction of rotation)", "rad", "deg"),
        Variable("omega", O, d.omega_rated, "Rotor speed", "rad/s", "rpm"),
        Variable("T_em", O, 0.0, "Electromagnetic torque on the rotor", "N.m", "kN.m"),
        Variable("slip", O, 0.0, "Slip 1 - omega/omega_sync"),
        Variable("P_el", O, 0.0, "Electrical input power", "W", "kW"),
        Variable("I_s", O, 0.0, "Stator current, rms of the space vector (induction-dq; 0 otherwise)", "A"),
    ]


def dq_variables(d) -> list[Variable]:
    """The induction-dq mode's equivalent circuit and supply events."""
    P = "parameter"
    ohm = [Variable(n, P, getattr(d, n), f"induction-dq: {text}, per phase of the star equivalent at f_grid",
                    "Ohm", None, 0.0, 1e9)
           for n, text in (("R_s", "stator resistance"), ("R_r", "rotor resistance referred to the stator"),
                           ("X_ls", "stator leakage reactance"), ("X_lr", "rotor leakage reactance referred to "
                            "the stator"), ("X_m", "magnetising reactance"))]
    return ohm + [
        Variable("V_line", P, d.V_line, "induction-dq: supply voltage, rms line to line", "V", "kV", 0.0, 1e7),
        Variable("rpm_initial", P, d.rpm_initial, "induction-dq, and the vfd ramp: rotor speed at the start",
                 "rpm", None, 0.0, 1e6),
        Variable("t_on", P, d.t_on, "induction-dq: supply switched on (direct on line; before the experiment's "
                 "start: running from the start in the balanced steady state); vfd: the ramp's start", "s", None,
                 -1e9, 1e9),
        Variable("t_fault", P, d.t_fault, "induction-dq: terminal short circuit from (see fault)", "s", None,
                 -1e9, 1e9),
        Variable("t_clear", P, d.t_clear, "induction-dq: short circuit cleared, supply back (reclosing)", "s",
                 None, -1e9, 1e9),
        Variable("dip_depth", P, d.dip_depth, "induction-dq: voltage dip, supply × (1 - dip_depth)", None, None,
                 0.0, 1.0),
        Variable("t_dip", P, d.t_dip, "induction-dq: voltage dip from", "s", None, -1e9, 1e9),
        Variable("dip_duration", P, d.dip_duration, "induction-dq: voltage dip duration", "s", None, 0.0, 1e9),
    ]


def _params(P, names) -> SimpleNamespace:
    """MotorParams' attributes (the parameter vector's symbols) and derived quantities."""
    p = SimpleNamespace(**{n: P[k] for k, n in enumerate(names)})
    mo.derived(p)
    p.dq = mo.dq_coefficients(p, p.fault)        # the String parameter's index in FAULTS
    return p


def messages(checks) -> tuple[str, ...]:
    return tuple(f"parameter {name}: {problem}" for _, name, problem in checks) + (
        f"step size: more than {MAX_SUBSTEPS} RK4 substeps of 0.2 tau_em (take a shorter step or a "
        "larger tau_em)",)


def _init(P, p, mode, checks):
    status = first_violated(checks)
    induction, dq_mode = mode == 1, mode == mo.DQ_MODE
    s_k = ca.if_else(induction, mo.breakdown_slip_bisection(ca, p.s_rated, p.breakdown_ratio, p.a_stator), 1.0)
    w_dq = p.rpm_initial * ca.pi / 30.0
    omega0 = ca.if_else(induction, p.omega_rated, ca.if_else(dq_mode, w_dq, mo.ramp_set_speed(ca, -1e300, p)))
    T0 = ca.if_else(induction, p.T_rated, ca.if_else(dq_mode, mo.dq_initial_torque(ca, w_dq, p.dq), 0.0))
    S0 = ca.vertcat(p.phi0, omega0, T0, 0.0, s_k, 0.0, 0.0, 0.0, 0.0, 0.0)
    return ca.Function("init", [P], [S0, status])


def _fold(step, n_x, aux0):
    """``step(x, aux)`` taken while k < n (aux[2]) over MAX_SUBSTEPS iterations as one
    CasADi fold (a loop in C; unrolled, 256 substeps were 1.5 MB of C)."""
    xk, aux = ca.MX.sym("xk", n_x + 1), ca.MX.sym("aux", aux0.numel())
    x, k = xk[0:n_x], xk[n_x]
    substep = ca.Function("substep", [xk, aux], [ca.vertcat(
        ca.if_else(k < aux[2], step(x, k, aux), x, True), k + 1)])
    return lambda x0: substep.fold(MAX_SUBSTEPS)(ca.vertcat(x0, 0.0), ca.repmat(aux0, 1, MAX_SUBSTEPS))[0:n_x]


def _update(P, p, mode, n_checks):
    S, U, t, dt = ca.MX.sym("S", N_STATE), ca.MX.sym("U", 1), ca.MX.sym("t"), ca.MX.sym("dt")
    c = ca.vertcat(*mo.coefficient_vector(p, mode, S[4]))
    T_load = U[0]
    n = mo.substeps(ca, dt, p.tau_em)
    # aux = (T_load, h, n, t, the ramp's 4 coefficients, coefficients); the vfd's set
    # speed held over each substep
    def lag_step(x, k, a):
        c_k = ca.vertcat(a[8], mo.ramp_speed(ca, a[3] + k * a[1], a[4], a[5], a[6], a[7]), a[10:])
        return mo.rk4_step(ca, x, a[0], c_k, a[1])
    lag = _fold(lag_step, 4, ca.vertcat(T_load, dt / n, n, t, *mo.ramp_coefficients(p), c))
    x = lag(S[0:4])
    prescribed = ca.vertcat(S[0] + c[1] * dt, c[1], T_load, S[3])     # independent of the start time
    S_lag = ca.vertcat(ca.if_else(mode == 0, prescribed, x, True), S[4:10])
    # induction-dq: aux = (T_load, h, n, t, coefficients); the fluxes set at the first step
    c_dq = ca.vertcat(*p.dq)
    n_dq = dq.substeps(ca, dt, c_dq)
    psi0 = ca.if_else(S[9] == 0, ca.vertcat(*mo.dq_start_flux(ca, S[1], t, c_dq)), S[5:9])
    flux = _fold(lambda x, k, a: dq.rk4_step(ca, x, a[3] + k * a[1], a[0], a[4:], a[1]), 6,
                 ca.vertcat(T_load, dt / n_dq, n_dq, t, c_dq))
    y = flux(ca.vertcat(S[0:2], psi0))
    S_dq = ca.vertcat(y[0:2], dq.air_gap_torque([y[2], y[3], y[4], y[5]], c_dq), 0.0, S[4], y[2:6], 1.0)
    S_next = ca.if_else(mode == mo.DQ_MODE, S_dq, S_lag, True)
    n_used = ca.if_else(mode == mo.DQ_MODE, n_dq, n)
    status = ca.if_else(ca.logic_and(mode != 0, n_used > MAX_SUBSTEPS), n_checks + 1, 0)
    return ca.Function("update", [P, S, U, t, dt], [S_next, status])


def _output(P, p, mode):
    S, U, t = ca.MX.sym("S", N_STATE), ca.MX.sym("U", 1), ca.MX.sym("t")
    c_dq = ca.vertcat(*p.dq)
    # induction-dq before its first step: the fluxes it will start from (the state's are 0)
    psi = ca.if_else(S[9] == 0, ca.vertcat(*mo.dq_start_flux(ca, S[1], t, c_dq)), S[5:9])
    psi = [psi[k] for k in range(4)]
    i = dq.currents(psi, c_dq)
    dq_on = mode == mo.DQ_MODE
    ripple = ca.if_else(mode == 2, mo.ripple_torque(ca, S[0], ca.vertcat(*mo.coefficient_vector(p, mode, 1.0))),
                        0.0)
    T_em = ca.if_else(dq_on, dq.air_gap_torque(psi, c_dq), S[2] + ripple)
    P_el = ca.if_else(dq_on, dq.electrical_power(ca, psi, t, c_dq), mo.electrical_power(ca, T_em, S[1], p.efficiency))
    I_s = ca.if_else(dq_on, mo.stator_current_rms(i, ca), 0.0)
    Y = ca.vertcat(S[0], S[1], T_em, mo.slip(S[1], p.omega_sync), P_el, I_s)
    return ca.Function("output", [P, S, U, t], [Y, 0.0 * t])


def make_model() -> NativeModel:
    m = NativeModel(
        identifier=IDENTIFIER,
        description=("Motor drive of a reciprocating-compressor train: prescribed speed, "
                     "induction motor (Kloss + first-order lag, or the dq model with its electrical "
                     "transients and supply events) or VFD speed loop"),
        variables=variables(), init=None, output=None, default_experiment=(0.0, 0.5, 1e-4))
    names = m.param_names()
    assert names[-2:] == ["mode", "fault"] and m.input_names() == ["T_load"]
    P = ca.MX.sym("P", len(names))
    p, mode = _params(P, names), P[names.index("mode")]
    checks = mo.parameter_checks(ca, p, mode)
    m.init, m.update, m.output = _init(P, p, mode, checks), _update(P, p, mode, len(checks)), _output(P, p, mode)
    m.messages = messages(checks)
    return m


def build_fmu(out_dir: Path) -> Path:
    """Build ``<out_dir>/MotorDrive.fmu`` and return its path."""
    return build_native_fmu(make_model(), Path(out_dir))

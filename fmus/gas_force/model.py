"""GasForce FMU definition: ports, parameters and the CasADi model functions over the
generic FMI 2.0 wrapper (native C, no Python at run time).

Per double-acting cylinder i = 1..n_cyl (``make_model(n_cyl, identifier)``, 4 by default):
inputs theta_i (crank angle from the cylinder's own head-end dead centre) and x_i (piston
displacement from the crank-end dead centre, + toward the head end); outputs the eq. (10) gas force F_gas_i = p_ce_i A_ce - p_he_i A_he (+ toward
the head end), both end pressures and the slope dF_gas_i/dx_i. Physics:
cosimshaft.physics.gas_force, the same expressions its numpy models run
(:func:`cylinder_force_slope`, :func:`cylinder_rules`). Modes (String parameter ``mode``):
``indicator`` (polytropic cycle with valve losses; Ps_i, Pd_i tunable between steps) or
``table`` (measured p(theta) read from ``table_file`` by ``gas_table.c`` when
initialisation ends, periodic cubic spline; the spline is evaluated here from the model
data D). Load events: each cylinder end's suction-valve unloader holds it at the
suction pressure over a window [unload_from, unload_until) (capacity control), every end is
unloaded until the input omega first reaches load_rpm (an unloaded start), and at
t_pressure_step every Ps and Pd steps by its factor (indicator mode). State: whether
load_rpm has been reached (a latch: the speed ripple about load_rpm must not chatter).
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import casadi as ca

from cosimshaft.fmubuild.native import NativeModel, Variable, build_native_fmu, first_violated
from cosimshaft.physics import gas_force as gf

IDENTIFIER = "GasForce"
#: cylinders of the default machine (one double-acting cylinder per throw); any other
#: count comes in as make_model's n_cyl
N_CYL = 4
MAX_CYL = 10
# physical upper bounds (beyond them the cycle's powers overflow: bore_1 = 1e300 gave
# "(34, 'Numerical result out of range')" naming no parameter)
MAX_LENGTH = 10.0         # m: bore, rod, stroke
MAX_PRESSURE = 1e9        # Pa: 10 000 bar
MAX_CLEARANCE = 10.0      # clearance volume / swept volume
MAX_EXPONENT = 2.0        # polytropic exponents (monatomic gas: 1.67)
SHARED = ("n_compression", "n_expansion", "loss_suction", "loss_discharge")
PER_CYL = ("bore", "d_rod", "Ps", "Pd", "clearance_he", "clearance_ce")

#: table mode: most data rows of a table (0.1 deg spacing over a revolution) and the
#: layout of the model data D (see gas_table.c)
MAX_ROWS = 3600
KNOTS = 2
COEF = KNOTS + MAX_ROWS + 1


def data_size(n_cyl: int = N_CYL) -> int:
    """Size of the model data D: the knots, then 4 spline coefficients per segment of each
    of the 2·n_cyl pressure columns."""
    return COEF + 4 * 2 * n_cyl * MAX_ROWS


DATA_SIZE = data_size()
C_SOURCE = Path(__file__).with_name("gas_table.c")


def variables(n_cyl: int = N_CYL) -> list[Variable]:
    d = gf.CylinderGas()
    P, I, O = "parameter", "input", "output"
    v = [Variable("mode", P, "indicator", f"Pressure model: {' | '.join(gf.GAS_MODES)}", choices=gf.GAS_MODES),
         Variable("table_file", P, "", f"Table mode: CSV of theta_deg, p_he_i, p_ce_i (i = 1..{n_cyl}) over one "
                  "revolution; a relative path is looked up in the working directory, then in the FMU "
                  f"resources (at most {MAX_ROWS} rows)"),
         Variable("stroke", P, d.stroke, "Piston stroke (all cylinders)", "m", "mm", 0.0, MAX_LENGTH)]
    for i in range(1, n_cyl + 1):
        v += [Variable(f"bore_{i}", P, d.bore, f"Cylinder {i} bore", "m", "mm", 0.0, MAX_LENGTH),
              Variable(f"d_rod_{i}", P, d.d_rod, f"Cylinder {i} piston-rod diameter", "m", "mm", 0.0, MAX_LENGTH),
              Variable(f"Ps_{i}", P, d.Ps, f"Cylinder {i} suction pressure (absolute; indicator mode)",
                       "Pa", "bar", 0.0, MAX_PRESSURE, variability="tunable"),
              Variable(f"Pd_{i}", P, d.Pd, f"Cylinder {i} discharge pressure (absolute; indicator mode)",
                       "Pa", "bar", 0.0, MAX_PRESSURE, variability="tunable"),
              Variable(f"clearance_he_{i}", P, d.clearance_he,
                       f"Cylinder {i} head-end clearance volume / head-end swept volume", None, None, 0.0,
                       MAX_CLEARANCE),
              Variable(f"clearance_ce_{i}", P, d.clearance_ce,
                       f"Cylinder {i} crank-end clearance volume / crank-end swept volume", None, None, 0.0,
                       MAX_CLEARANCE)]
    v += [Variable("n_compression", P, d.n_compression, "Polytropic exponent of compression", None, None,
                   1.0, MAX_EXPONENT),
          Variable("n_expansion", P, d.n_expansion, "Polytropic exponent of clearance-gas re-expansion",
                   None, None, 1.0, MAX_EXPONENT),
          Variable("loss_suction", P, d.loss_suction, "Suction valve loss fraction (cylinder at Ps*(1 - loss))",
                   None, None, 0.0, 1.0),
          Variable("loss_discharge", P, d.loss_discharge,
                   "Discharge valve loss fraction (cylinder at Pd*(1 + loss))", None, None, 0.0, 1.0)]
    v += event_variables(n_cyl)
    for i in range(1, n_cyl + 1):
        v.append(Variable(f"theta_{i}", I, 0.0, f"Crank angle of throw {i} from its head-end dead centre, "
                          "+ in the direction of rotation, unwrapped", "rad", "deg", -1e12, 1e12))
    for i in range(1, n_cyl + 1):
        v.append(Variable(f"x_{i}", I, d.stroke, f"Piston {i} displacement from the crank-end dead centre, "
                          "+ toward the head end (stroke at theta = 0; unused in table mode)", "m", "mm",
                          -MAX_LENGTH, MAX_LENGTH))
    v.append(Variable("omega", I, 0.0, "Shaft speed, for the unloaded start (connect motor.omega; "
                      "unconnected: 0, so load_rpm > 0 keeps every end unloaded)", "rad/s", "rpm", -1e6, 1e6))
    for i in range(1, n_cyl + 1):
        v += [Variable(f"F_gas_{i}", O, 0.0, f"Gas force on piston {i}, p_ce*A_ce - p_he*A_he, + toward the "
                       "head end (cylinder axis)", "N", "kN"),
              Variable(f"p_he_{i}", O, d.Ps, f"Cylinder {i} head-end pressure (absolute)", "Pa", "bar"),
              Variable(f"p_ce_{i}", O, d.Ps, f"Cylinder {i} crank-end pressure (absolute)", "Pa", "bar"),
              Variable(f"dFdx_{i}", O, 0.0, f"Slope dF_gas_{i}/dx_{i} at fixed crank angle: the gas-spring "
                       "stiffness of the polytropic phases (0 on the valve lines and in table mode)", "N/m")]
    return v


def event_variables(n_cyl: int = N_CYL) -> list[Variable]:
    """The load events: unloader windows per cylinder end, the unloaded start, the
    pressure step."""
    P = "parameter"
    v = []
    for i in range(1, n_cyl + 1):
        for end, name in (("he", "head end"), ("ce", "crank end")):
            v += [Variable(f"unload_from_{end}_{i}", P, 0.0, f"Cylinder {i} {name} unloaded (suction valve held "
                           "open) from", "s", None, -1e9, 1e9),
                  Variable(f"unload_until_{end}_{i}", P, 0.0, f"Cylinder {i} {name} unloaded until (equal to "
                           f"unload_from_{end}_{i}: never)", "s", None, -1e9, 1e9)]
    return v + [
        Variable("load_rpm", P, 0.0, "Unloaded start: every end unloaded until the input omega first reaches "
                 "this speed (0: loaded from the start)", "rpm", None, 0.0, 1e6),
        Variable("t_pressure_step", P, 1e9, "Indicator mode: from this time every Ps and Pd is multiplied by "
                 "its step factor", "s", None, -1e9, 1e9),
        Variable("Ps_step_factor", P, 1.0, "Suction pressure after t_pressure_step / before", None, None, 0.0, 1e3),
        Variable("Pd_step_factor", P, 1.0, "Discharge pressure after t_pressure_step / before", None, None, 0.0,
                 1e3)]


def _cylinders(P, names, n_cyl: int) -> list[SimpleNamespace]:
    """Per cylinder CylinderGas' attributes as the parameter vector's symbols."""
    at = {n: P[k] for k, n in enumerate(names)}
    return [SimpleNamespace(stroke=at["stroke"], **{n: at[f"{n}_{i}"] for n in PER_CYL},
                            **{n: at[n] for n in SHARED}) for i in range(1, n_cyl + 1)]


def _checks(cyls, table, at):
    """(violated, message) of every rule, cylinder by cylinder: table mode checks the
    geometry only; the operating point again after the pressure step."""
    out = []
    for i, cyl in enumerate(cyls, start=1):
        for violated, field, problem, group in gf.cylinder_rules(ca, cyl):
            name = field if field in SHARED else f"{field}_{i}"
            out.append((violated if group == 0 else ca.logic_and(ca.logic_not(table), violated),
                        f"parameter {name}: {problem}"))
    for i, cyl in enumerate(cyls, start=1):
        after = SimpleNamespace(**{**vars(cyl), "Ps": cyl.Ps * at["Ps_step_factor"], "Pd": cyl.Pd * at["Pd_step_factor"]})
        for violated, field, problem, group in gf.cylinder_rules(ca, after):
            if group > 0 and field in ("Ps", "Pd", "clearance_he", "clearance_ce"):
                name = field if field in SHARED else f"{field}_{i}"
                out.append((ca.logic_and(ca.logic_not(table), violated),
                            f"parameter {name} after the pressure step (Ps_step_factor, Pd_step_factor): {problem}"))
    return out


def _table_pressures(D, theta, columns):
    """The spline of each of ``columns`` (0..n-1 p_he_1..n, n..2n-1 p_ce_1..n) in D at crank
    angle theta [rad]: the segment by bisection over the knots, then Horner."""
    n_seg, theta0 = D[0], D[1]
    phase = theta0 + gf.mod_2pi(ca, theta - theta0)
    seg = ca.fmin(ca.low(D[KNOTS:KNOTS + MAX_ROWS + 1], phase), n_seg - 1)
    dx = phase - D[KNOTS + seg]
    return [((D[COEF + (4 * col + 3) * MAX_ROWS + seg] * dx + D[COEF + (4 * col + 2) * MAX_ROWS + seg]) * dx
             + D[COEF + (4 * col + 1) * MAX_ROWS + seg]) * dx + D[COEF + 4 * col * MAX_ROWS + seg]
            for col in columns]


def _output(P, names, cyls, table, status):
    n_cyl = len(cyls)
    S, U, t = ca.MX.sym("S", 1), ca.MX.sym("U", 2 * n_cyl + 1), ca.MX.sym("t")
    D = ca.MX.sym("D", data_size(n_cyl))
    at = {n: P[k] for k, n in enumerate(names)}
    start_unloaded = ca.logic_not(gf.start_loaded(ca, S[0], U[2 * n_cyl], at["load_rpm"]))
    stepped = t >= at["t_pressure_step"]
    Y = []
    for i, cyl in enumerate(cyls):
        k = gf.cylinder_constants(cyl)
        k = [ca.if_else(stepped, a, b) for a, b in zip(
            gf.stepped_constants(k, at["Ps_step_factor"], at["Pd_step_factor"]), k)]
        he_off, ce_off = (ca.logic_or(start_unloaded, gf.unloaded(ca, t, at[f"unload_from_{end}_{i + 1}"],
                                                                  at[f"unload_until_{end}_{i + 1}"]))
                          for end in ("he", "ce"))
        F_ind, he_ind, ce_ind, slope = gf.cylinder_force_slope(ca, U[i], U[n_cyl + i], k, he_off, ce_off)
        he_tab, ce_tab = _table_pressures(D, U[i], (i, n_cyl + i))
        he_tab, ce_tab = ca.if_else(he_off, k[3], he_tab), ca.if_else(ce_off, k[3], ce_tab)
        F_tab = ce_tab * k[2] - he_tab * k[1]
        # both branches evaluated (no short circuit): the output's Jacobian sparsity then
        # tells each output's true inputs (theta_i, x_i), which modelDescription declares
        Y += [ca.if_else(table, ca.vertcat(F_tab, he_tab, ce_tab, 0.0),
                         ca.vertcat(F_ind, he_ind, ce_ind, slope))]
    return ca.Function("output", [P, S, U, t, D], [ca.vertcat(*Y), status])


def _update(P, names, n_cyl: int):
    S, U, t, dt, D = (ca.MX.sym("S", 1), ca.MX.sym("U", 2 * n_cyl + 1), ca.MX.sym("t"), ca.MX.sym("dt"),
                      ca.MX.sym("D", data_size(n_cyl)))
    at = {n: P[k] for k, n in enumerate(names)}
    latch = ca.if_else(gf.start_loaded(ca, S[0], U[2 * n_cyl], at["load_rpm"]), 1.0, 0.0)
    return ca.Function("update", [P, S, U, t, dt, D], [latch, 0.0 * t])


def _description(n_cyl: int) -> str:
    count = "four" if n_cyl == 4 else str(n_cyl)      # the default FMU's text as before
    plural = "s" if n_cyl > 1 else ""
    return (f"Gas forces of {count} double-acting compressor cylinder{plural} (paper eq. 10): "
            "indicator cycle with valve losses or a measured p(theta) table (periodic cubic spline)")


def make_model(n_cyl: int = N_CYL, identifier: str = IDENTIFIER) -> NativeModel:
    """The GasForce FMU of ``n_cyl`` double-acting cylinders (1 … MAX_CYL); ``identifier``
    names the FMU (two machines' FMUs load in one process)."""
    if not 1 <= n_cyl <= MAX_CYL:
        raise ValueError(f"n_cyl = {n_cyl}: must be in 1 … {MAX_CYL}")
    m = NativeModel(
        identifier=identifier, description=_description(n_cyl),
        variables=variables(n_cyl), init=None, output=None, default_experiment=(0.0, 0.5, 1e-4),
        c_sources={C_SOURCE.name: C_SOURCE.read_text()},
        c_defines={"GT_N_CYL": n_cyl, "GT_MAX_ROWS": MAX_ROWS, "GT_KNOTS": KNOTS, "GT_COEF": COEF,
                   "GT_MODE_TABLE": gf.GAS_MODES.index("table")},
        data_size=data_size(n_cyl), data_loader="GasForce_load_table")
    names = m.param_names()
    assert names[-2:] == ["mode", "table_file"]
    P = ca.MX.sym("P", len(names))
    cyls, table = _cylinders(P, names, n_cyl), P[len(names) - 2] == gf.GAS_MODES.index("table")
    checks = _checks(cyls, table, {n: P[k] for k, n in enumerate(names)})
    status = first_violated(checks)
    D = ca.MX.sym("D", data_size(n_cyl))
    m.init = ca.Function("init", [P, D], [ca.MX(0.0), status])
    m.output = _output(P, names, cyls, table, status)
    m.update = _update(P, names, n_cyl)
    m.messages = tuple(msg for _, msg in checks)
    return m


def build_fmu(out_dir: Path, n_cyl: int = N_CYL, identifier: str = IDENTIFIER) -> Path:
    """Build ``<out_dir>/<identifier>.fmu`` of ``n_cyl`` cylinders and return its path."""
    return build_native_fmu(make_model(n_cyl, identifier), Path(out_dir))

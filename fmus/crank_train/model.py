"""CrankTrain FMU definition: ports, parameters and the CasADi functions over the generic
FMI 2.0 wrapper (native C, no Python at run time).

Physics: cosimshaft.physics.crank_train — the RK4 substep and the outputs of its three
stepper variants (``ct_*`` the lumped chain and journals, ``ctb_*`` the spinning FE body on
its films, ``ctr_*`` on rigid journals), generated from the same CasADi expressions the
numpy :class:`CrankTrain` evaluates, and its parameter rules, initial state, pin-contact
eigenvalue estimate, parameter vector, torsional chain and the FE body's substep bound
(ops-generic, here with ``ct.CASADI_OPS``).
This module declares the variables, maps the FMU parameters onto the physics functions'
arguments and holds the C glue. The step itself is ``crank_stepper.c`` (the model's own
C): the substep count from h·λ_max and ``max_substep`` (as :meth:`CrankTrain._substeps`,
capped at :data:`MAX_SUBSTEPS`), the substeps, the blow-up guard (fmi2Discard, state
kept). When initialisation ends ``crank_stepper.c`` also prepares the model data D: the
stepper's parameter vector (:func:`param_vector` of the FMU parameters) and the torsional
chain's top frequency (a Jacobi eigen-solve of :func:`torsion_matrices`).

State S: [x (NX), u of the last step (NU), piston positions at x (n_throws), substeps of the
last step, 1 if they were the implicit–explicit ones]. The outputs are those of the state and
the inputs of the last step (no direct feedthrough, as the co-simulation expects).

Sizes: a :class:`~cosimshaft.physics.crank_train.Layout` (``make_model(layout, identifier)``;
the module-level tables below are the default layout's). Only the default geometry has the
FE body: another layout's FMU carries the lumped variant alone and refuses
``shaft_model = fe`` in its parameter rules.
"""
from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import casadi as ca

from cosimshaft.fmubuild.native import NativeModel, Variable, build_native_fmu, first_violated
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics import pin_contact as pc

IDENTIFIER = "CrankTrain"
DEFAULT_LAYOUT = ct.DEFAULT_LAYOUT
C_SOURCE = Path(__file__).with_name("crank_stepper.c")
MAX_SUBSTEPS = ct.MAX_SUBSTEPS

# (name, unit, display unit, description, min) of the scalar parameters
SCALARS = [
    ("r", "m", "mm", "Crank radius (stroke / 2)", 0.0),
    ("l", "m", "mm", "Conrod length, centre to centre", 0.0),
    ("J_hub_motor", "kg.m2", None, "Coupling hub inertia, motor side", 0.0),
    ("J_hub_crank", "kg.m2", None, "Coupling hub (+ flywheel) inertia, crankshaft side", 0.0),
    ("k_motor_shaft", "N.m/rad", "kN.m/rad", "Motor shaft torsional stiffness rotor -> hub", 0.0),
    ("c_motor_shaft", "N.m.s/rad", None, "Motor shaft torsional damping", 0.0),
    ("k_coupling", "N.m/rad", "kN.m/rad", "Elastic coupling torsional stiffness", 0.0),
    ("c_coupling", "N.m.s/rad", None, "Elastic coupling torsional damping", 0.0),
    ("k_crank_input", "N.m/rad", "kN.m/rad", "Crankshaft input end stiffness hub -> throw 1", 0.0),
    ("c_crank_input", "N.m.s/rad", None, "Crankshaft input end damping", 0.0),
    ("g", "m/s2", None, "Gravitational acceleration (acts in -y)", 0.0),
    ("omega0", "rad/s", "rpm", "Initial speed of every inertia", None),
    ("T_initial", "N.m", "kN.m", "Torque pre-twisting the chain at t = 0", None),
    ("max_substep", "s", "ms", "Largest substep, RK4 or implicit-explicit (accuracy bound)", 0.0),
    ("R_pin", "m", "mm", "Crosshead pin radius", 0.0),
    ("L_pin", "m", "mm", "Small-end bushing contact length", 0.0),
    ("E_pin", "Pa", "MPa", "Young's modulus of the pin", 0.0),
    ("nu_pin", None, None, "Poisson ratio of the pin", 0.0),
    ("E_bush", "Pa", "MPa", "Young's modulus of the bushing", 0.0),
    ("nu_bush", None, None, "Poisson ratio of the bushing", 0.0),
    ("C_max", "N.s/m", None, "Hybrid contact: full step damping C_max (paper eq. 12)", 0.0),
    ("h_max", "m", "um", "Hybrid contact: penetration of full damping h_max (paper eq. 12)", 0.0),
    ("mu_s", None, None, "Pin friction: static coefficient (paper eq. 5)", 0.0),
    ("mu_d", None, None, "Pin friction: dynamic coefficient (paper eq. 5)", 0.0),
    ("v_s", "m/s", None, "Pin friction: stiction velocity limit v_s (paper eq. 5)", 0.0),
    ("v_d", "m/s", None, "Pin friction: full dynamic friction from v_d (paper eq. 5)", 0.0),
    ("blowup_factor", None, None, "Penetration / clearance beyond which a step is discarded", 0.0),
    ("K_rub", "N/m", None, "Main-journal rub contact stiffness", 0.0),
    ("C_rub", "N.s/m", None, "Main-journal rub contact damping", 0.0),
    ("mu_rub", None, None, "Main-journal rub friction coefficient", 0.0),
]
# (name, unit, display, description, min, one per: throw | section (between throws) | journal)
ARRAYS = [
    ("m_rec", "kg", None, "Reciprocating mass of throw {i} (piston, rod, crosshead, 1/3 conrod)", 0.0, "throw"),
    ("m_rot", "kg", None, "Rotating conrod mass at crank pin {i}", 0.0, "throw"),
    ("J_throw", "kg.m2", None, "Inertia of crank throw {i} about the shaft axis", 0.0, "throw"),
    ("crank_phase_deg", "deg", None, "Crank phase of throw {i}", None, "throw"),
    ("cylinder_angle_deg", "deg", None, "Cylinder axis angle of throw {i} in the bearing frame", None, "throw"),
    ("k_crank", "N.m/rad", "kN.m/rad", "Crankshaft stiffness between throws {i} and {i}+1", 0.0, "section"),
    ("c_crank", "N.m.s/rad", None, "Crankshaft damping between throws {i} and {i}+1", 0.0, "section"),
    ("c_abs", "N.m.s/rad", None, "Absolute (bearing drag) damping of throw {i}", 0.0, "throw"),
    ("m_journal", "kg", None, "Crankshaft mass carried by main journal {i} (lumped shaft; fe: the FE mass)", 0.0,
     "journal"),
    ("c_bearing", "m", "mm", "Radial clearance of main bearing {i} (rub contact beyond it)", 0.0, "journal"),
    ("clearance", "m", "mm", "Radial crosshead-pin clearance of throw {i} (0: ideal joint)", 0.0, "throw"),
    ("restitution", None, None, "Coefficient of restitution of pin contact {i}, in (0, 1]", 0.0, "throw"),
    ("m_small_end", "kg", None, "Conrod small-end share of m_rec_{i} (moves with the bushing)", 0.0, "throw"),
]


def _count(layout, per: str) -> int:
    """Entries of an ARRAYS parameter under ``layout``."""
    return {"throw": layout.n_throws, "section": layout.n_throws - 1, "journal": layout.n_journals}[per]
# physical upper bounds by unit (beyond them the train is no compressor and its numbers
# overflow: k_coupling = 1e300 asked 1e146 substeps), and of the dimensionless ones
MAX_BY_UNIT = {"m": 10.0, "kg": 1e6, "kg.m2": 1e6, "N.m/rad": 1e12, "N.m.s/rad": 1e9, "m/s2": 1e3,
               "rad/s": 1e4, "N.m": 1e9, "s": 1.0, "Pa": 1e13, "N.s/m": 1e12, "N/m": 1e14, "m/s": 1e3,
               "deg": 720.0}
MAX_BY_NAME = {"nu_pin": 0.5, "nu_bush": 0.5, "mu_s": 2.0, "mu_d": 2.0, "mu_rub": 2.0,
               "blowup_factor": 1e6}
BEARING_META = {"F": ("N", "kN", "Film force on journal {j}, {a} (bearing frame)"),
                "K": ("N/m", None, "Film stiffness {a} of bearing {j}, dF = -K dx"),
                "C": ("N.s/m", None, "Film damping {a} of bearing {j}, dF = -C dv")}
OUT_META = {
    "theta": ("rad", "deg", "Crank angle of throw {i} from its head-end dead centre"),
    "x": ("m", "mm", "Piston displacement {i} from crank-end dead centre, + toward head"),
    "v": ("m/s", None, "Piston velocity {i}"),
    "a": ("m/s2", None, "Piston acceleration {i}"),
    "x_err": ("m", "mm", "Piston displacement {i} minus the ideal-joint value at the same crank motion"),
    "v_err": ("m/s", None, "Piston velocity {i} minus the ideal-joint value"),
    "a_err": ("m/s2", None, "Piston acceleration {i} minus the ideal-joint value"),
    "F_contact": ("N", "kN", "Crosshead-pin contact normal force {i} (ideal joint: conrod force)"),
    "pen": ("m", "um", "Crosshead-pin penetration {i} (0 for an ideal joint)"),
    "F_friction": ("N", None, "Crosshead-pin friction force {i} on the pin, along the tangent"),
    "contact": (None, None, "Crosshead-pin contact flag {i} (1 in contact; 1 for an ideal joint)"),
    "xj": ("m", "um", "Main journal {i} centre x (horizontal, cylinder axis), bearing frame"),
    "yj": ("m", "um", "Main journal {i} centre y (vertical up), bearing frame"),
    "vxj": ("m/s", None, "Main journal {i} velocity x, bearing frame"),
    "vyj": ("m/s", None, "Main journal {i} velocity y, bearing frame"),
    "omegaj": ("rad/s", "rpm", "Main journal {i} spin speed"),
    "rub": ("m", "um", "Rub depth at main bearing {i}: eccentricity beyond the clearance"),
    "M_rub": ("N.m", None, "Rub friction moment on main journal {i}'s spin (opposes it; 0 off the bush)"),
    "sigma_jf": ("Pa", "MPa", "Bending stress K_b*32*M/(pi d^3) at main-journal fillet {i} (worse face by the "
                 "equivalent stress), from the FE body's elastic field; 0 for the lumped shaft"),
    "tau_jf": ("Pa", "MPa", "Torsional stress K_t*16*T/(pi d^3) at main-journal fillet {i} (that face), from the "
               "FE body; 0 for the lumped shaft"),
    "sigma_pf": ("Pa", "MPa", "Bending stress at crank-pin fillet {i} (worse web face), from the FE body; 0 for "
                 "the lumped shaft"),
    "tau_pf": ("Pa", "MPa", "Torsional stress at crank-pin fillet {i} (that face), from the FE body; 0 for the "
               "lumped shaft"),
}
def sizes(layout=DEFAULT_LAYOUT) -> SimpleNamespace:
    """The FMU's tables of a layout: inputs, outputs, the state S and the model data D."""
    z = SimpleNamespace()
    #: the FMU inputs: the stepper's u without the references it fills itself
    z.INPUT_NAMES = [n for n in layout.u_index() if "_ref_" not in n]
    z.OUTPUTS = layout.OUTPUT_NAMES[:-2]          # energy and max_pen_ratio stay internal
    z.N_TORSION = 1 + layout.N_SHAFT + ct.N_MODES   # DOFs of torsion_matrices (lumped: modes inert)
    # state layout
    z.S_X, z.S_U = 0, layout.NX
    z.S_XREF = z.S_U + layout.NU
    z.S_NSUB = z.S_XREF + layout.n_throws
    z.S_IMEX = z.S_NSUB + 1          # 1 when the last step's substeps were the implicit–explicit ones
    z.N_STATE = z.S_IMEX + 1
    # model data D: the stepper's parameter vector, then λ of torsion, contacts, rub
    z.D_LAM = layout.NP
    z.DATA_SIZE = layout.NP + 3
    return z


# the default layout's tables (the default FMU, its tests)
_DEFAULT = sizes()
INPUT_NAMES, OUTPUTS, N_TORSION = _DEFAULT.INPUT_NAMES, _DEFAULT.OUTPUTS, _DEFAULT.N_TORSION
S_X, S_U, S_XREF, S_NSUB, S_IMEX, N_STATE = (_DEFAULT.S_X, _DEFAULT.S_U, _DEFAULT.S_XREF, _DEFAULT.S_NSUB,
                                             _DEFAULT.S_IMEX, _DEFAULT.N_STATE)
D_LAM, DATA_SIZE = _DEFAULT.D_LAM, _DEFAULT.DATA_SIZE


def _upper(name: str, unit: str | None) -> float | None:
    return MAX_BY_NAME.get(name, MAX_BY_UNIT.get(unit))


def default_params(layout=DEFAULT_LAYOUT) -> ct.CrankTrainParams:
    """The parameters' start values: the default machine, or for another layout
    :meth:`CrankTrainParams.for_throws` (the default's per-throw values, phases 360/n apart)."""
    if layout == DEFAULT_LAYOUT:
        return ct.CrankTrainParams()
    d = ct.CrankTrainParams.for_throws(layout.n_throws)
    assert d.layout == layout, (d.layout, layout)
    return d


def _shaft_model_description(layout) -> str:
    lumped = "lumped (J_throw, k_crank_input, k_crank, c_crank chain, journals of m_journal)"
    if not layout.has_fe:
        return (f"Crankshaft hub -> throws: {lumped}; fe is refused at initialisation: the FE crankshaft "
                "exists for the default geometry only (4 throws, 5 FE journals)")
    return (f"Crankshaft hub -> throws: {lumped} | fe (the FE crankshaft of the default geometry as one "
            "Craig-Bampton body spinning with the crank angle: journal and pin centres plus "
            f"{ct.N_BODY_MODES} fixed-interface modes, the joints at the deformed pins, the films at the "
            "journals, the 5th FE journal on bearing 4's film; damping beta*K with beta = c/k of the "
            "lumped sections; J_throw, k_crank_input, k_crank, m_journal unused)")


def variables(layout=DEFAULT_LAYOUT) -> list[Variable]:
    d = default_params(layout)
    P = "parameter"
    v = [Variable(n, P, float(getattr(d, n)), desc, unit, disp, lo, _upper(n, unit))
         for n, unit, disp, desc, lo in SCALARS]
    for n, unit, disp, desc, lo, per in ARRAYS:
        v += [Variable(f"{n}_{i + 1}", P, float(getattr(d, n)[i]), desc.format(i=i + 1), unit, disp, lo,
                       _upper(n, unit)) for i in range(_count(layout, per))]
    v.append(Variable("journal_support", P, d.journal_support,
                      "Main journals: film (lateral DOFs on the bearing inputs) | rigid (held centred)",
                      choices=ct.JOURNAL_SUPPORTS))
    v.append(Variable("shaft_model", P, d.shaft_model, _shaft_model_description(layout), choices=ct.SHAFT_MODELS))
    v.append(Variable("fe_stepper", P, d.fe_stepper,
                      "Substep of the fe body on films: auto (the cheaper by the substep rule, each step) | rk4 "
                      "(classical RK4, every term explicit) | imex (ARK4(3)6L[2]SA, the films' damping implicit: "
                      "nonlinear films' C of 1e7 N.s/m and more no longer set the substep)",
                      choices=ct.FE_STEPPERS))
    v += [Variable(f"contact_model_{i + 1}", P, d.contact_model[i],
                   f"Pin contact law of throw {i + 1}: {' | '.join(pc.MODELS)} (Lankarani-Nikravesh, improved "
                   "elastic foundation, paper's hybrid)", choices=pc.MODELS) for i in range(layout.n_throws)]
    z = sizes(layout)
    for name in z.INPUT_NAMES:
        v.append(_input(name, d))
    for name in z.OUTPUTS:
        v.append(_output(name))
    return v


def _input(name: str, d) -> Variable:
    i = name.rsplit("_", 1)[-1]
    if name == "phi_motor":
        return Variable(name, "input", 0.0, "Motor rotor angle", "rad", "deg")
    if name == "omega_motor":
        return Variable(name, "input", d.omega0, "Motor rotor speed", "rad/s", "rpm")
    if name.startswith("F_gas"):
        return Variable(name, "input", 0.0, f"Gas force on piston {i}, + toward the head end", "N", "kN")
    if name.startswith("dFdx"):
        return Variable(name, "input", 0.0, f"Gas-force slope dF_gas_{i}/dx_{i} from the gas model "
                        "(0: the force is held over the step)", "N/m")
    port = name.rsplit("_", 1)[0]
    unit, disp, desc = BEARING_META[port[0]]
    return Variable(name, "input", 0.0, desc.format(j=i, a=port[1:] or port), unit, disp)


def _output(name: str) -> Variable:
    if name == "T_motor_end":
        return Variable(name, "output", 0.0, "Coupling torque at the motor end (motor shaft section)", "N.m", "kN.m")
    if name == "T_crank_end":
        return Variable(name, "output", 0.0, "Coupling torque at the crankshaft end", "N.m", "kN.m")
    q, i = name.rsplit("_", 1)
    unit, disp, desc = OUT_META[q]
    return Variable(name, "output", 0.0, desc.format(i=i), unit, disp)


# ---- the parameters as symbols ------------------------------------------------------------
def params(P, names, layout=DEFAULT_LAYOUT) -> SimpleNamespace:
    """CrankTrainParams' attributes as the FMU parameter vector's symbols (arrays as
    tuples; the Strings as their indices: ``journal_support``, ``shaft_model``,
    ``fe_stepper``, ``contact_code``), with their ``layout``."""
    at = {n: P[k] for k, n in enumerate(names)}
    p = SimpleNamespace(**{n: at[n] for n, *_ in SCALARS})
    for n, *_rest, per in ARRAYS:
        setattr(p, n, tuple(at[f"{n}_{i + 1}"] for i in range(_count(layout, per))))
    p.journal_support, p.shaft_model, p.fe_stepper = at["journal_support"], at["shaft_model"], at["fe_stepper"]
    p.contact_code = tuple(at[f"contact_model_{i + 1}"] for i in range(layout.n_throws))
    p.layout = layout
    return p


def _fe(p):
    """shaft_model is fe, as a condition on the symbols."""
    return p.shaft_model == ct.SHAFT_MODELS.index("fe")


def param_vector(p) -> ca.MX:
    """:func:`cosimshaft.physics.crank_train.param_entries` of the symbolic parameters."""
    film = p.journal_support == ct.JOURNAL_SUPPORTS.index("film")
    return ca.vertcat(*ct.param_entries(p, _fe(p), film, p.contact_code, ops=ct.CASADI_OPS))


def torsion_matrices(p, pv) -> tuple[ca.MX, ca.MX]:
    """M, K of :func:`cosimshaft.physics.crank_train.torsional_chain_matrices` (motor rotor
    held) of the shaft block in pv, over N_TORSION DOFs (lumped: the mode block M = I,
    K = 0, eigenvalues 0)."""
    q = p.layout.unpack(pv)
    shaft = {k: q[f"shaft_{k}"] for k in ("S", "Mbm", "K", "w2")}
    return ct.torsional_chain_matrices(p, shaft, ct.N_MODES, ops=ct.CASADI_OPS)


def body_bound_terms(pv, u) -> list[ca.MX]:
    """:func:`cosimshaft.physics.crank_train.body_bound_terms` (S_K, S_C as N_LAT² matrices,
    k0, c0) of the parameter vector pv on the films of u, then S_C without the films'
    damping (the implicit–explicit substep's bound); the FE body's layout."""
    lay = ct.FE_LAYOUT
    S_K, S_C, k0, c0 = ct.body_bound_terms(lay.unpack(pv), u, ops=ct.CASADI_OPS)
    S_C0 = ct.body_bound_terms(lay.unpack(pv), u, ops=ct.CASADI_OPS, film_damping=False)[1]
    n = lay.N_LAT
    mat = lambda S: ca.reshape(ca.vertcat(*S), n, n)
    return [mat(S_K), mat(S_C), k0, c0, mat(S_C0)]


# ---- model functions ------------------------------------------------------------------------
def _variants(layout) -> tuple[int, ...]:
    """The stepper variants the FMU carries: the FE body's only for its geometry."""
    return (0, 1, 2) if layout.has_fe else (0,)


def _stepper_inputs(U, x, layout):
    """u from the FMU inputs U, the journal references from x (the piston references
    are set apart)."""
    n_film = layout.N_FILM_U
    return ca.vertcat(U[:n_film], x[layout.REF_X.tolist()], U[n_film:], ca.MX.zeros(layout.n_throws))


def _outputs(x, u, pv, fe, layout):
    """The outputs of the variant pv selects (fe: on films or rigid journals)."""
    g = [ct.functions(v, layout)[1](x, u, pv) for v in _variants(layout)]
    if not layout.has_fe:
        return g[0]
    variant = pv[layout.P_LATERAL]
    return ca.if_else(fe, ca.if_else(variant == 1.0, g[1], g[2], True), g[0], True)


def _description(layout) -> str:
    shaft = "lumped or Craig-Bampton-reduced FE" if layout.has_fe else "lumped"
    return (f"Crank train: {layout.n_throws} exact slider-crank throws on a torsional chain (motor shaft, elastic "
            f"coupling, crankshaft {shaft}) with main-journal lateral DOFs")


def make_model(layout=DEFAULT_LAYOUT, identifier: str = IDENTIFIER) -> NativeModel:
    """The CrankTrain FMU of a machine's sizes ``layout``; ``identifier`` names the FMU
    (its model identifier and file): two machines' FMUs load in one process."""
    z = sizes(layout)
    m = NativeModel(
        identifier=identifier, description=_description(layout),
        variables=variables(layout), init=None, output=None, default_experiment=(0.0, 0.5, 1e-4),
        c_sources={C_SOURCE.name: C_SOURCE.read_text()}, data_size=z.DATA_SIZE, data_loader="CrankTrain_prepare",
        init_inputs=True, c_update="CrankTrain_step")
    names = m.param_names()
    assert m.input_names() == z.INPUT_NAMES and m.output_names() == list(z.OUTPUTS)
    P, U, D = ca.MX.sym("P", len(names)), ca.MX.sym("U", len(z.INPUT_NAMES)), ca.MX.sym("D", z.DATA_SIZE)
    p = params(P, names, layout)
    fe = _fe(p)
    rules = ct.parameter_rules(p, fe, ops=ct.CASADI_OPS)
    status = first_violated(rules)
    pv = D[:layout.NP]
    # init: x0, the inputs at the start with their references, the pistons' positions
    ns, k0 = layout.N_SHAFT, layout.param_index("shaft_K")
    Ks = ca.reshape(pv[k0:k0 + ns ** 2], ns, ns).T[1:, 1:]
    x0 = ct.initial_state(p, Ks, ops=ct.CASADI_OPS, fe_on=ca.if_else(fe, 1.0, 0.0))
    u0 = _stepper_inputs(U, x0, layout)
    xref = _outputs(x0, u0, pv, fe, layout)[layout.OUT_X.tolist()]
    u0[layout.U_XREF:] = xref
    S0 = ca.vertcat(x0, u0, xref, ca.MX.zeros(z.N_STATE - layout.NX - layout.NU - layout.n_throws))
    m.init = ca.Function("init", [P, U, D], [S0, status])
    S, t = ca.MX.sym("S", z.N_STATE), ca.MX.sym("t")
    Y = _outputs(S[z.S_X:z.S_X + layout.NX], S[z.S_U:z.S_U + layout.NU], pv, fe, layout)[:len(z.OUTPUTS)]
    m.output = ca.Function("output", [P, S, U, t, D], [Y, 0.0 * t])
    m.messages = tuple(f"parameter {name}: {problem}" for _, name, problem in rules) + STEP_MESSAGES
    m.c_defines = _c_defines(names, len(rules), layout)
    m.extra_functions = _extra_functions(names, layout)
    return m


#: messages of the step (crank_stepper.c selects them by CT_MSG_* + position)
STEP_MESSAGES = (
    f"max_substep asks more RK4 substeps than a step may take (at most {MAX_SUBSTEPS}; take a shorter "
    "step or a larger max_substep)",
    *(f"more RK4 substeps needed than a step may take (at most {MAX_SUBSTEPS}, h*lambda <= 1) by {cause}"
      for cause in ("the torsional chain (its stiffest section among k_motor_shaft, k_coupling, "
                    "k_crank_input, k_crank_i)",
                    "the pin contacts (clearance_i, E_pin, E_bush, restitution_i, C_max)",
                    "the FE body (shaft, film inputs K, C, K_rub, C_rub)",
                    "the film inputs K, C (the bearing's coefficients over m_journal)",
                    "the rub contact (K_rub, C_rub)",
                    "the FE body (shaft, film inputs K, K_rub, C_rub; the films' damping implicit)")),
    "the crank-train state became non-finite in an RK4 substep: the step is too large for the contact "
    "stiffness (retry with a smaller step)",
    "pin penetration beyond blowup_factor times the clearance (retry with a smaller step)",
)


def _c_defines(names, n_rules, layout=DEFAULT_LAYOUT) -> dict[str, int | float]:
    z, lay = sizes(layout), layout
    defines = {
            "CT_NX": lay.NX, "CT_NU": lay.NU, "CT_NP": lay.NP, "CT_NY": len(lay.OUTPUT_NAMES),
            "CT_N_INPUTS": len(z.INPUT_NAMES), "CT_N_FILM_U": lay.N_FILM_U,
            "CT_N_PORTS": len(ct.BEARING_PORTS), "CT_N_JOURNALS": lay.n_journals, "CT_N_THROWS": lay.n_throws,
            "CT_JB": lay.idx_journal(0)[0], "CT_IDX_TAU": lay.IDX_TAU, "CT_U_XREF": lay.U_XREF,
            "CT_U_SLOPE": lay.U_SLOPE, "CT_U_FRAME": lay.U_FRAME, "CT_X_FRAME": lay.idx_angle(1),
            "CT_X_FRAME_SPEED": lay.idx_speed(1), "CT_N_LAT": lay.N_LAT, "CT_FE_H_LAMBDA": ct.FE_H_LAMBDA,
            "CT_OUT_X": int(lay.OUT_X[0]), "CT_P_LATERAL": lay.P_LATERAL,
            "CT_P_M_JOURNAL": lay.param_index("m_journal"), "CT_P_K_RUB": lay.param_index("K_rub"),
            "CT_P_C_RUB": lay.param_index("C_rub"),
            "CT_N_TORSION": z.N_TORSION, "CT_MAX_SUBSTEPS": MAX_SUBSTEPS,
            "CT_S_U": z.S_U, "CT_S_XREF": z.S_XREF, "CT_S_NSUB": z.S_NSUB, "CT_S_IMEX": z.S_IMEX,
            "CT_N_STATE": z.N_STATE, "CT_D_LAM": z.D_LAM,
            "CT_FE": ct.SHAFT_MODELS.index("fe"), "CT_FILM": ct.JOURNAL_SUPPORTS.index("film"),
            "CT_MSG_ACCURACY": n_rules + 1, "CT_MSG_TORSION": n_rules + 2, "CT_MSG_CONTACTS": n_rules + 3,
            "CT_MSG_FE_LATERAL": n_rules + 4, "CT_MSG_FILM": n_rules + 5, "CT_MSG_RUB": n_rules + 6,
            "CT_MSG_FE_IMEX": n_rules + 7, "CT_MSG_NONFINITE": n_rules + 8, "CT_MSG_BLOWUP": n_rules + 9,
            "CT_STEPPER_RK4": ct.FE_STEPPERS.index("rk4"), "CT_STEPPER_IMEX": ct.FE_STEPPERS.index("imex"),
            "CT_IMEX_H_LAMBDA": ct.imex.IMEX_H_LAMBDA, "CT_IMEX_COST": ct.imex.IMEX_COST,
            "CT_N_RULES": n_rules}
    if not lay.has_fe:             # crank_stepper.c: the FE body's functions left out (the default's defines unchanged)
        defines["CT_NO_FE"] = 1
    return defines


def _extra_functions(names, layout=DEFAULT_LAYOUT):
    """The generated functions crank_stepper.c calls: the RK4 substep and outputs of the
    three variants, the FE body's implicit–explicit substep, the preparation of D, the FE
    body's substep bound (a layout without the FE body: the lumped variant and D's
    preparation alone)."""
    P = ca.MX.sym("P", len(names))
    p = params(P, names, layout)
    fe = _fe(p)
    pv = param_vector(p)
    M, K = torsion_matrices(p, pv)
    codes = p.contact_code
    lam_contact = ct.contact_lambda(p, codes, pv[layout.param_index("E_eff")], ops=ct.CASADI_OPS)
    lam_rub = ct.rub_lambda(p.m_journal, p.K_rub, p.C_rub, ops=ct.CASADI_OPS)
    rules = ct.parameter_rules(p, fe, ops=ct.CASADI_OPS)
    prepare = ca.Function("CrankTrain_pvec", [P], [pv, ca.densify(M), ca.densify(K), lam_contact, lam_rub,
                                                   first_violated(rules)])
    steppers = [fn for v in _variants(layout) for fn in (ct.functions(v, layout)[2], ct.functions(v, layout)[1])]
    if not layout.has_fe:
        return [*steppers, prepare]
    pvs, us = ca.MX.sym("pv", layout.NP), ca.MX.sym("u", layout.NU)
    body = ca.Function("CrankTrain_body", [pvs, us], [ca.densify(s) for s in body_bound_terms(pvs, us)])
    return [*steppers, ct.imex_function(), prepare, body]


def build_fmu(out_dir: Path, layout=DEFAULT_LAYOUT, identifier: str = IDENTIFIER) -> Path:
    """Build ``<out_dir>/<identifier>.fmu`` of the sizes ``layout`` and return its path."""
    return build_native_fmu(make_model(layout, identifier), Path(out_dir))

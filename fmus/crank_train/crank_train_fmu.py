"""CrankTrain FMU: thin adapter over cosimshaft.physics.crank_train, stepping with the
compiled stepper shipped in resources/cranktrain_stepper/."""
from pathlib import Path

import numpy as np
from pythonfmu.enums import Fmi2Status

from cosimshaft.fmubuild.slave import CosimSlave, StepRejected, default_experiment
from cosimshaft.physics import crank_train as ct
from cosimshaft.physics.pin_contact import MODELS

# (name, unit, display unit, description, min) of the scalar parameters
_SCALARS = [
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
    ("max_substep", "s", "ms", "Largest RK4 substep (accuracy bound)", 0.0),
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
# (name, unit, display, description, min, count)
_ARRAYS = [
    ("m_rec", "kg", None, "Reciprocating mass of throw {i} (piston, rod, crosshead, 1/3 conrod)", 0.0, 4),
    ("m_rot", "kg", None, "Rotating conrod mass at crank pin {i}", 0.0, 4),
    ("J_throw", "kg.m2", None, "Inertia of crank throw {i} about the shaft axis", 0.0, 4),
    ("crank_phase_deg", "deg", None, "Crank phase of throw {i}", None, 4),
    ("cylinder_angle_deg", "deg", None, "Cylinder axis angle of throw {i} in the bearing frame", None, 4),
    ("k_crank", "N.m/rad", "kN.m/rad", "Crankshaft stiffness between throws {i} and {i}+1", 0.0, 3),
    ("c_crank", "N.m.s/rad", None, "Crankshaft damping between throws {i} and {i}+1", 0.0, 3),
    ("c_abs", "N.m.s/rad", None, "Absolute (bearing drag) damping of throw {i}", 0.0, 4),
    ("m_journal", "kg", None, "Crankshaft mass carried by main journal {i} (lumped shaft; fe: the FE mass)", 0.0, 4),
    ("c_bearing", "m", "mm", "Radial clearance of main bearing {i} (rub contact beyond it)", 0.0, 4),
    ("clearance", "m", "mm", "Radial crosshead-pin clearance of throw {i} (0: ideal joint)", 0.0, 4),
    ("restitution", None, None, "Coefficient of restitution of pin contact {i}, in (0, 1]", 0.0, 4),
    ("m_small_end", "kg", None, "Conrod small-end share of m_rec_{i} (moves with the bushing)", 0.0, 4),
]
# physical upper bounds by unit (beyond them the train is no compressor and its numbers
# overflow: k_coupling = 1e300 asked 1e146 substeps), and of the dimensionless ones
_MAX_BY_UNIT = {"m": 10.0, "kg": 1e6, "kg.m2": 1e6, "N.m/rad": 1e12, "N.m.s/rad": 1e9, "m/s2": 1e3,
                "rad/s": 1e4, "N.m": 1e9, "s": 1.0, "Pa": 1e13, "N.s/m": 1e12, "N/m": 1e14, "m/s": 1e3,
                "deg": 720.0}
_MAX_BY_NAME = {"nu_pin": 0.5, "nu_bush": 0.5, "mu_s": 2.0, "mu_d": 2.0, "mu_rub": 2.0,
                "blowup_factor": 1e6}


def _upper(name: str, unit: str | None) -> float | None:
    return _MAX_BY_NAME.get(name, _MAX_BY_UNIT.get(unit))


_BEARING_UNITS = {"F": ("N", "kN", "Film force on journal {j}, {a} (bearing frame)"),
                  "K": ("N/m", None, "Film stiffness {a} of bearing {j}, dF = -K dx"),
                  "C": ("N.s/m", None, "Film damping {a} of bearing {j}, dF = -C dv")}
_OUT_META = {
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
}


class CrankTrain(CosimSlave):
    description = ("Crank train: 4 exact slider-crank throws on a torsional chain (motor shaft, "
                   "elastic coupling, crankshaft lumped or Craig-Bampton-reduced FE) with "
                   "main-journal lateral DOFs")
    default_experiment = default_experiment(stop_time=0.5, step_size=1e-4)
    state_attrs = ("_x", "_u", "_y")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = ct.CrankTrainParams()
        for name, unit, disp, desc, lo in _SCALARS:
            self.parameter(name, float(getattr(d, name)), desc, unit, disp, min=lo, max=_upper(name, unit))
        for name, unit, disp, desc, lo, n in _ARRAYS:
            for i in range(n):
                self.parameter(f"{name}_{i + 1}", float(getattr(d, name)[i]),
                               desc.format(i=i + 1), unit, disp, min=lo, max=_upper(name, unit))
        self.parameter("journal_support", d.journal_support,
                       "Main journals: film (lateral DOFs on the bearing inputs) | rigid (held centred)")
        self.parameter("shaft_model", d.shaft_model,
                       "Crankshaft hub -> throws: lumped (J_throw, k_crank_input, k_crank, c_crank chain) | "
                       f"fe (Craig-Bampton-reduced FE crankshaft of the default geometry: torsion with "
                       f"{ct.N_MODES} fixed-interface modes, and the journals' lateral motion on the shaft's "
                       f"bending with {ct.N_BMODES} modes, the 5th FE journal on bearing 4's film; damping "
                       "beta*K with beta = c/k of the lumped sections; J_throw, k_crank_input, k_crank, "
                       "m_journal unused)")
        for i in range(ct.N_THROWS):
            self.parameter(f"contact_model_{i + 1}", d.contact_model[i],
                           f"Pin contact law of throw {i + 1}: {' | '.join(MODELS)} "
                           "(Lankarani-Nikravesh, improved elastic foundation, paper's hybrid)")
        # inputs live in self._uin (the u entries but the references the stepper fills itself)
        names = ct.u_index()
        self._u_pos = np.array([k for k, n in enumerate(names) if "_ref_" not in n])
        self._u_names = [names[k] for k in self._u_pos]
        self._uin = np.zeros(len(self._u_names))
        at = {n: k for k, n in enumerate(self._u_names)}
        self.input("phi_motor", 0.0, "Motor rotor angle", "rad", "deg", index=at["phi_motor"])
        self.input("omega_motor", d.omega0, "Motor rotor speed", "rad/s", "rpm", index=at["omega_motor"])
        for i in range(ct.N_THROWS):
            self.input(f"F_gas_{i + 1}", 0.0, f"Gas force on piston {i + 1}, + toward the head end", "N", "kN",
                       index=at[f"F_gas_{i + 1}"])
        for i in range(ct.N_THROWS):
            self.input(f"dFdx_{i + 1}", 0.0, f"Gas-force slope dF_gas_{i + 1}/dx_{i + 1} from the gas model "
                       "(0: the force is held over the step)", "N/m", index=at[f"dFdx_{i + 1}"])
        for j in range(ct.N_JOURNALS):
            for port in ct.BEARING_PORTS:
                unit, disp, desc = _BEARING_UNITS[port[0]]
                self.input(f"{port}_{j + 1}", 0.0, desc.format(j=j + 1, a=port[1:] or port), unit, disp,
                           index=at[f"{port}_{j + 1}"])
        assert len(self._vec_in) == len(self._uin), "every u entry is an input"
        # outputs read straight from the stepper's output vector (no per-name attributes)
        self._y = np.zeros(len(ct.OUTPUT_NAMES))
        self.output("T_motor_end", 0.0, "Coupling torque at the motor end (motor shaft section)",
                    "N.m", "kN.m", index=0)
        self.output("T_crank_end", 0.0, "Coupling torque at the crankshaft end", "N.m", "kN.m", index=1)
        for k, name in enumerate(ct.OUTPUT_NAMES[2:-2], start=2):   # energy, max_pen_ratio stay internal
            q, i = name.rsplit("_", 1)
            unit, disp, desc = _OUT_META[q]
            self.output(name, 0.0, desc.format(i=i), unit, disp, index=k)
        self._x = np.zeros(ct.NX)
        self._u = np.zeros(ct.NU)
        self._model = None

    def _params(self) -> ct.CrankTrainParams:
        kw = {name: getattr(self, name) for name, *_ in _SCALARS}
        kw["journal_support"] = self.journal_support
        kw["shaft_model"] = self.shaft_model
        kw["contact_model"] = tuple(getattr(self, f"contact_model_{i + 1}") for i in range(ct.N_THROWS))
        for name, *_rest, n in _ARRAYS:
            kw[name] = tuple(getattr(self, f"{name}_{i + 1}") for i in range(n))
        return ct.CrankTrainParams(**kw)

    def check_parameters(self):
        for name, problem in self._params().check():
            self.require(False, name, problem)

    def _library(self):
        """The compiled stepper shipped in the FMU; None → CasADi's virtual machine."""
        from cosimshaft.fmubuild.cranktrain_c import LIB_NAME, CompiledStepper
        path = Path(self.resources or ".") / "cranktrain_stepper" / LIB_NAME
        if path.exists():
            return CompiledStepper(path)
        self.log(f"CrankTrain: compiled stepper {path} missing, using CasADi's virtual machine "
                 "(slow)", Fmi2Status.warning)
        return None

    def setup(self):
        self._model = ct.CrankTrain(self._params(), library=self._library())
        self._x = self._model.x.copy()
        self._u = self._gather()
        self._model.set_reference(self._u)
        self._model.u = self._u
        self._publish()

    def _gather(self) -> np.ndarray:
        u = np.zeros(ct.NU)
        u[self._u_pos] = self._uin
        return u

    def _publish(self, y=None):
        self._y = self._model.outputs() if y is None else y

    def step(self, t, dt):
        m = self._model
        m.x, m.u = self._x, self._u
        try:
            m.step(dt, self._gather(), self._y)
        except FloatingPointError as exc:
            m.x, m.u = self._x, self._u
            raise StepRejected(str(exc)) from None
        y = m.outputs()
        ratio = y[-1]
        if ratio > m.p.blowup_factor:      # penetration far beyond the clearance: blow-up
            m.x, m.u = self._x, self._u
            raise StepRejected(f"pin penetration reached {ratio:.3g}× the clearance "
                               f"(limit blowup_factor = {m.p.blowup_factor:g}); retry with a smaller step")
        self._x, self._u = m.x, m.u
        self._publish(y)

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self._model is not None:
            self._model.x, self._model.u = self._x, self._u

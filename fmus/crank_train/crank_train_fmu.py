"""CrankTrain FMU: thin adapter over cosimshaft.physics.crank_train."""
import numpy as np

from cosimshaft.fmubuild.slave import CosimSlave, default_experiment
from cosimshaft.physics import crank_train as ct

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
]
# (name, unit, display, description, min, count)
_ARRAYS = [
    ("m_rec", "kg", None, "Reciprocating mass of throw {i} (piston, rod, crosshead, 1/3 conrod)", 0.0, 4),
    ("m_rot", "kg", None, "Rotating conrod mass at crank pin {i}", 0.0, 4),
    ("J_throw", "kg.m2", None, "Inertia of crank throw {i} about the shaft axis", 0.0, 4),
    ("crank_phase_deg", None, None, "Crank phase of throw {i} [deg]", None, 4),
    ("cylinder_angle_deg", None, None, "Cylinder axis angle of throw {i} in the bearing frame [deg]", None, 4),
    ("k_crank", "N.m/rad", "kN.m/rad", "Crankshaft stiffness between throws {i} and {i}+1", 0.0, 3),
    ("c_crank", "N.m.s/rad", None, "Crankshaft damping between throws {i} and {i}+1", 0.0, 3),
    ("c_abs", "N.m.s/rad", None, "Absolute (bearing drag) damping of throw {i}", 0.0, 4),
    ("m_journal", "kg", None, "Crankshaft mass carried by main journal {i}", 0.0, 4),
    ("c_bearing", "m", "mm", "Radial clearance of main bearing {i} (rub indicator)", 0.0, 4),
]
_BEARING_UNITS = {"F": ("N", "kN", "Film force on journal {j}, {a} (bearing frame)"),
                  "K": ("N/m", None, "Film stiffness {a} of bearing {j}, dF = -K dx"),
                  "C": ("N.s/m", None, "Film damping {a} of bearing {j}, dF = -C dv")}
_OUT_META = {
    "theta": ("rad", "deg", "Crank angle of throw {i} from its head-end dead centre"),
    "x": ("m", "mm", "Piston displacement {i} from crank-end dead centre, + toward head"),
    "v": ("m/s", None, "Piston velocity {i}"),
    "a": ("m/s2", None, "Piston acceleration {i}"),
    "F_contact": ("N", "kN", "Crosshead-pin contact force {i} (ideal joint: conrod force)"),
    "pen": ("m", "um", "Crosshead-pin penetration {i} (0 for an ideal joint)"),
    "xj": ("m", "um", "Main journal {i} centre x (horizontal, cylinder axis), bearing frame"),
    "yj": ("m", "um", "Main journal {i} centre y (vertical up), bearing frame"),
    "vxj": ("m/s", None, "Main journal {i} velocity x, bearing frame"),
    "vyj": ("m/s", None, "Main journal {i} velocity y, bearing frame"),
    "omegaj": ("rad/s", "rpm", "Main journal {i} spin speed"),
    "rub": ("m", "um", "Rub depth at main bearing {i}: eccentricity beyond the clearance"),
}


class CrankTrain(CosimSlave):
    description = ("Crank train: 4 exact slider-crank throws on a lumped torsional chain "
                   "(motor shaft, elastic coupling, crankshaft) with main-journal lateral DOFs")
    default_experiment = default_experiment(stop_time=0.5, step_size=1e-4)
    state_attrs = ("_x", "_u")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = ct.CrankTrainParams()
        for name, unit, disp, desc, lo in _SCALARS:
            self.parameter(name, float(getattr(d, name)), desc, unit, disp, min=lo)
        for name, unit, disp, desc, lo, n in _ARRAYS:
            for i in range(n):
                self.parameter(f"{name}_{i + 1}", float(getattr(d, name)[i]),
                               desc.format(i=i + 1), unit, disp, min=lo)
        self.parameter("journal_support", d.journal_support,
                       "Main journals: film (lateral DOFs on the bearing inputs) | rigid (held centred)")
        self.input("phi_motor", 0.0, "Motor rotor angle", "rad", "deg")
        self.input("omega_motor", d.omega0, "Motor rotor speed", "rad/s", "rpm")
        for i in range(ct.N_THROWS):
            self.input(f"F_gas_{i + 1}", 0.0, f"Gas force on piston {i + 1}, + toward the head end", "N", "kN")
        for j in range(ct.N_JOURNALS):
            for port in ct.BEARING_PORTS:
                unit, disp, desc = _BEARING_UNITS[port[0]]
                self.input(f"{port}_{j + 1}", 0.0, desc.format(j=j + 1, a=port[1:] or port), unit, disp)
        self.output("T_motor_end", 0.0, "Coupling torque at the motor end (motor shaft section)", "N.m", "kN.m")
        self.output("T_crank_end", 0.0, "Coupling torque at the crankshaft end", "N.m", "kN.m")
        for name in ct.OUTPUT_NAMES[2:]:
            q, i = name.rsplit("_", 1)
            unit, disp, desc = _OUT_META[q]
            self.output(name, 0.0, desc.format(i=i), unit, disp)
        self._u_names = ct.u_index()[:ct.NU - 4 * ct.N_JOURNALS]
        self._x = np.zeros(ct.NX)
        self._u = np.zeros(ct.NU)
        self._model = None

    def _params(self) -> ct.CrankTrainParams:
        kw = {name: getattr(self, name) for name, *_ in _SCALARS}
        kw["journal_support"] = self.journal_support
        for name, *_rest, n in _ARRAYS:
            kw[name] = tuple(getattr(self, f"{name}_{i + 1}") for i in range(n))
        return ct.CrankTrainParams(**kw)

    def check_parameters(self):
        for name, problem in self._params().check():
            self.require(False, name, problem)

    def setup(self):
        self._model = ct.CrankTrain(self._params())
        self._x = self._model.x.copy()
        self._u = self._gather()
        self._model.set_reference(self._u)
        self._model.u = self._u
        self._publish()

    def _gather(self) -> np.ndarray:
        u = np.zeros(ct.NU)
        u[:len(self._u_names)] = [getattr(self, n) for n in self._u_names]
        return u

    def _publish(self):
        for name, value in zip(ct.OUTPUT_NAMES, self._model.outputs()):
            setattr(self, name, float(value))

    def step(self, t, dt):
        m = self._model
        m.x = self._x
        m.step(dt, self._gather())
        self._x, self._u = m.x, m.u
        self._publish()

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self._model is not None:
            self._model.x, self._model.u = self._x, self._u

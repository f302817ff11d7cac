"""MotorDrive FMU: thin adapter over cosimshaft.physics.motor."""
import numpy as np

from cosimshaft.fmubuild.slave import CosimSlave, default_experiment
from cosimshaft.physics.motor import MODES, MotorDrive as MotorModel, MotorParams


class MotorDrive(CosimSlave):
    description = ("Motor drive of a reciprocating-compressor train: prescribed speed, "
                   "induction motor (Kloss + first-order lag) or VFD speed loop")
    default_experiment = default_experiment(stop_time=0.5, step_size=1e-4)
    state_attrs = ("_state", "_y")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = MotorParams()
        self._y = np.array([d.phi0, d.omega_rated, 0.0, 0.0, 0.0])   # phi, omega, T_em, slip, P_el
        self.parameter("mode", d.mode, f"Drive model: {' | '.join(MODES)}")
        self.parameter("P_rated", d.P_rated, "Rated shaft power", "W", "kW", min=0.0)
        self.parameter("rpm_rated", d.rpm_rated, "Rated speed (slip at rated load from it)", "rpm", min=0.0)
        self.parameter("poles", d.poles, "Number of poles (even)")
        self.parameter("f_grid", d.f_grid, "Supply frequency", "Hz", min=0.0)
        self.parameter("J_rotor", d.J_rotor, "Rotor inertia incl. fans and balance ring", "kg.m2", min=0.0)
        self.parameter("breakdown_ratio", d.breakdown_ratio, "Pull-out torque / rated torque (Kloss)", min=1.0)
        self.parameter("a_stator", d.a_stator, "Kloss stator-resistance term a = R1/R2' (0: simple Kloss)", min=0.0)
        self.parameter("tau_em", d.tau_em, "Electromagnetic torque lag time constant", "s", min=0.0)
        self.parameter("efficiency", d.efficiency, "Motor efficiency (P_el from shaft power)", min=0.0, max=1.0)
        self.parameter("rpm_set", d.rpm_set, "Set speed in prescribed and vfd modes", "rpm", min=0.0)
        self.parameter("Kp", d.Kp, "VFD speed-loop proportional gain", "N.m.s/rad", min=0.0)
        self.parameter("Ki", d.Ki, "VFD speed-loop integral gain", "N.m/rad", min=0.0)
        self.parameter("T_max", d.T_max, "VFD torque limit", "N.m", "kN.m", min=0.0)
        self.parameter("phi0", d.phi0, "Initial rotor angle", "rad", "deg")
        self.input("T_load", 0.0, "Shaft torque demanded by the train at the motor end", "N.m", "kN.m")
        self.output("phi", d.phi0, "Rotor angle (positive in the direction of rotation)", "rad", "deg", index=0)
        self.output("omega", d.omega_rated, "Rotor speed", "rad/s", "rpm", index=1)
        self.output("T_em", 0.0, "Electromagnetic torque on the rotor", "N.m", "kN.m", index=2)
        self.output("slip", 0.0, "Slip 1 - omega/omega_sync", index=3)
        self.output("P_el", 0.0, "Electrical input power", "W", "kW", index=4)
        self._model = None
        self._state = [0.0, 0.0, 0.0, 0.0]

    def _params(self) -> MotorParams:
        names = MotorParams.__dataclass_fields__
        kw = {n: getattr(self, n) for n in names}
        return MotorParams(**kw)

    def check_parameters(self):
        for name, problem in self._params().check():
            self.require(False, name, problem)

    def setup(self):
        self._model = MotorModel(self._params())
        self._state = list(self._model.state)
        self._publish()

    def _publish(self):
        m = self._model
        self._y[:] = (m.phi, m.omega, m.T_em, m.slip, m.P_el)

    def step(self, t, dt):
        m = self._model
        m.state = list(self._state)
        m.step(t, dt, self.T_load)
        self._state = list(m.state)
        self._publish()

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        if self._model is not None:
            self._model.state = list(self._state)

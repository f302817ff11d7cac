"""GasForce FMU: thin adapter over cosimshaft.physics.gas_force.

Per double-acting cylinder i = 1..4: inputs theta_i (crank angle from the cylinder's own
head-end dead centre) and x_i (piston displacement from the crank-end dead centre, + toward
the head end); outputs the eq. (10) gas force F_gas_i = p_ce_i A_ce - p_he_i A_he (+ toward
the head end) and both end pressures. Mode ``indicator`` (polytropic cycle with valve
losses) or ``table`` (measured p(theta), periodic cubic spline).
"""

import numpy as np

from cosimshaft.fmubuild.slave import CosimSlave, ParameterError, default_experiment
from cosimshaft.physics.gas_force import (GAS_MODES, CylinderGas, GasParameterError, GasTable,
                                          IndicatorCycle)

N_CYL = 4
# physical upper bounds (beyond them the cycle's powers overflow: bore_1 = 1e300 gave
# "(34, 'Numerical result out of range')" naming no parameter)
MAX_LENGTH = 10.0         # m: bore, rod, stroke
MAX_PRESSURE = 1e9        # Pa: 10 000 bar
MAX_CLEARANCE = 10.0      # clearance volume / swept volume
MAX_EXPONENT = 2.0        # polytropic exponents (monatomic gas: 1.67)
_SHARED = ("n_compression", "n_expansion", "loss_suction", "loss_discharge")
_PER_CYL = ("bore", "d_rod", "Ps", "Pd", "clearance_he", "clearance_ce")


class GasForce(CosimSlave):
    description = ("Gas forces of four double-acting compressor cylinders (paper eq. 10): "
                   "indicator cycle with valve losses or a measured p(theta) table "
                   "(periodic cubic spline)")
    default_experiment = default_experiment(stop_time=0.5, step_size=1e-4)
    # outputs live in _y (F_gas_i, p_he_i, p_ce_i, dFdx_i per cylinder), inputs in _uin
    # (theta_1..4, x_1..4): one numpy take/assign per fmi2Get/SetReal
    state_attrs = ("_y",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        d = CylinderGas()
        self._y = np.zeros(4 * N_CYL)
        self._uin = np.zeros(2 * N_CYL)
        self.parameter("mode", "indicator", f"Pressure model: {' | '.join(GAS_MODES)}")
        self.parameter("table_file", "",
                       "Table mode: CSV of theta_deg, p_he_i, p_ce_i (i = 1..4) over one "
                       "revolution; a relative path is looked up in the working directory, "
                       "then in the FMU resources")
        self.parameter("stroke", d.stroke, "Piston stroke (all cylinders)", "m", "mm", min=0.0, max=MAX_LENGTH)
        for i in range(1, N_CYL + 1):
            self.parameter(f"bore_{i}", d.bore, f"Cylinder {i} bore", "m", "mm", min=0.0, max=MAX_LENGTH)
            self.parameter(f"d_rod_{i}", d.d_rod, f"Cylinder {i} piston-rod diameter", "m", "mm",
                           min=0.0, max=MAX_LENGTH)
            self.parameter(f"Ps_{i}", d.Ps, f"Cylinder {i} suction pressure (absolute; indicator mode)",
                           "Pa", "bar", min=0.0, max=MAX_PRESSURE, tunable=True)
            self.parameter(f"Pd_{i}", d.Pd, f"Cylinder {i} discharge pressure (absolute; indicator mode)",
                           "Pa", "bar", min=0.0, max=MAX_PRESSURE, tunable=True)
            self.parameter(f"clearance_he_{i}", d.clearance_he,
                           f"Cylinder {i} head-end clearance volume / head-end swept volume",
                           min=0.0, max=MAX_CLEARANCE)
            self.parameter(f"clearance_ce_{i}", d.clearance_ce,
                           f"Cylinder {i} crank-end clearance volume / crank-end swept volume",
                           min=0.0, max=MAX_CLEARANCE)
        self.parameter("n_compression", d.n_compression, "Polytropic exponent of compression",
                       min=1.0, max=MAX_EXPONENT)
        self.parameter("n_expansion", d.n_expansion,
                       "Polytropic exponent of clearance-gas re-expansion", min=1.0, max=MAX_EXPONENT)
        self.parameter("loss_suction", d.loss_suction,
                       "Suction valve loss fraction (cylinder at Ps*(1 - loss))", min=0.0, max=1.0)
        self.parameter("loss_discharge", d.loss_discharge,
                       "Discharge valve loss fraction (cylinder at Pd*(1 + loss))", min=0.0,
                       max=1.0)
        for i in range(1, N_CYL + 1):
            self.input(f"theta_{i}", 0.0, f"Crank angle of throw {i} from its head-end dead "
                       "centre, + in the direction of rotation, unwrapped", "rad", "deg", index=i - 1)
            self.input(f"x_{i}", d.stroke, f"Piston {i} displacement from the crank-end dead "
                       "centre, + toward the head end (stroke at theta = 0; unused in table mode)", "m", "mm",
                       index=N_CYL + i - 1)
        for i in range(1, N_CYL + 1):
            k = 4 * (i - 1)
            self._y[k + 1:k + 3] = d.Ps
            self.output(f"F_gas_{i}", 0.0, f"Gas force on piston {i}, p_ce*A_ce - p_he*A_he, "
                        "+ toward the head end (cylinder axis)", "N", "kN", index=k)
            self.output(f"p_he_{i}", d.Ps, f"Cylinder {i} head-end pressure (absolute)",
                        "Pa", "bar", index=k + 1)
            self.output(f"p_ce_{i}", d.Ps, f"Cylinder {i} crank-end pressure (absolute)",
                        "Pa", "bar", index=k + 2)
            self.output(f"dFdx_{i}", 0.0, f"Slope dF_gas_{i}/dx_{i} at fixed crank angle: the gas-spring "
                        "stiffness of the polytropic phases (0 on the valve lines and in table mode)",
                        "N/m", index=k + 3)
        self._model = None
        self._table = None
        self._key = None
        self._A_he = self._A_ce = None

    # ---- parameters -----------------------------------------------------------------
    def _cylinder(self, i: int) -> CylinderGas:
        kw = {n: getattr(self, f"{n}_{i}") for n in _PER_CYL}
        kw.update({n: getattr(self, n) for n in _SHARED})
        return CylinderGas(stroke=self.stroke, **kw)

    @staticmethod
    def _fmu_name(field: str, i: int) -> str:
        return f"{field}_{i}" if field in _PER_CYL else field

    def _check_cylinders(self, geometry_only: bool):
        for i in range(1, N_CYL + 1):
            for field, problem in self._cylinder(i).problems(geometry_only):
                self.require(False, self._fmu_name(field, i), problem)

    def check_parameters(self):
        self.require(self.mode in GAS_MODES, "mode",
                     f"unknown mode; allowed values: {' | '.join(GAS_MODES)}")
        self._check_cylinders(geometry_only=self.mode == "table")
        if self.mode == "table":
            self.require(bool(self.table_file.strip()), "table_file",
                         "table mode needs a gas pressure table file")
            try:
                path = self.resolve_file(self.table_file)
                self._table = GasTable.from_csv(path, n_cylinders=N_CYL)
            except (OSError, ValueError) as exc:
                self.require(False, "table_file", f"cannot use gas pressure table: {exc}")

    def setup(self):
        cyls = [self._cylinder(i) for i in range(1, N_CYL + 1)]
        self._A_he = np.array([c.A_he for c in cyls])
        self._A_ce = np.array([c.A_ce for c in cyls])
        if self.mode == "indicator":
            self._rebuild()
        self._evaluate()

    def _tunables(self):
        return tuple(getattr(self, f"{n}_{i}") for i in range(1, N_CYL + 1) for n in ("Ps", "Pd"))

    def _rebuild(self):
        """(Re)build the indicator model; Ps_i/Pd_i are tunable between steps."""
        self._check_cylinders(geometry_only=False)
        try:
            self._model = IndicatorCycle([self._cylinder(i) for i in range(1, N_CYL + 1)])
        except GasParameterError as exc:  # pragma: no cover - caught by the check above
            raise ParameterError(f"{type(self).__name__}: {exc}") from exc
        self._key = self._tunables()

    # ---- stepping --------------------------------------------------------------------
    def _evaluate(self):
        theta = self._uin[:N_CYL].tolist()
        if self.mode == "indicator":
            F, p_he, p_ce, slope = self._model.force_slope_scalar(theta, self._uin[N_CYL:].tolist())
        else:
            F, p_he, p_ce = self._table.force(np.array(theta), self._A_he, self._A_ce)
            slope = [0.0] * N_CYL
        y = self._y
        y[0::4], y[1::4], y[2::4], y[3::4] = F, p_he, p_ce, slope

    def step(self, t, dt):
        if self.mode == "indicator" and self._tunables() != self._key:
            self._rebuild()
        self._evaluate()

"""TorqueReplay FMU: plays a measured torque (and speed) record, for comparison with the
crank train's coupling torque. Thin adapter over cosimshaft.physics.torque_record; the
record is a CSV or its binary form (.npz, read without parsing text: what ``cosimshaft
validate`` hands it)."""

from cosimshaft.fmubuild.slave import CosimSlave, default_experiment
from cosimshaft.physics.torque_record import (END_BEHAVIOURS, INTERPOLATIONS, RecordRangeError,
                                              TorqueRecord)


class TorqueReplay(CosimSlave):
    description = ("Replays a measured shaft-torque record (CSV or .npz: time, T_meas, "
                   "optional omega_meas) with linear/cubic/hold interpolation, time offset and "
                   "hold/repeat/error end behaviour")
    default_experiment = default_experiment(stop_time=0.5, step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter("file", "", "Record CSV (header: time [s], T_meas [N.m], optional "
                       "omega_meas [rad/s]) or its binary form .npz (arrays time [s], T_meas "
                       "[N.m], optional omega_meas [rad/s]); a relative path is looked up in "
                       "the working directory, then in the FMU resources")
        self.parameter("interpolation", "linear",
                       f"Interpolation between samples: {' | '.join(INTERPOLATIONS)}")
        self.parameter("end", "hold", "Outside the record: hold (last/first value) | "
                       "repeat (periodic wrap) | error (step fails)")
        self.parameter("time_offset", 0.0, "The record sample at time tau plays at "
                       "simulation time tau + time_offset", "s")
        self.output("T_meas", 0.0, "Measured shaft torque (+ in the direction of rotation "
                    "as recorded)", "N.m", "kN.m")
        self.output("omega_meas", 0.0, "Measured shaft speed; 0 when the record has no "
                    "omega_meas column", "rad/s", "rpm")
        self._record = None
        self._t0 = 0.0

    def setup_experiment(self, start_time, stop_time, tolerance):
        self._t0 = float(start_time or 0.0)

    def check_parameters(self):
        self.require(self.interpolation in INTERPOLATIONS, "interpolation",
                     f"unknown interpolation; allowed values: {' | '.join(INTERPOLATIONS)}")
        self.require(self.end in END_BEHAVIOURS, "end",
                     f"unknown end behaviour; allowed values: {' | '.join(END_BEHAVIOURS)}")
        self.require(bool(self.file.strip()), "file", "no torque record file given")
        try:
            path = self.resolve_file(self.file)
            self._record = TorqueRecord.from_file(path, interpolation=self.interpolation,
                                                  end=self.end, time_offset=self.time_offset)
        except (OSError, ValueError) as exc:
            self.require(False, "file", f"cannot use torque record: {exc}")
        try:
            self._record.record_time(self._t0)
        except RecordRangeError as exc:
            self.require(False, "time_offset", f"start time outside the record: {exc}")

    def setup(self):
        if not self._record.has_omega:
            self.log(f"TorqueReplay: {self._record.source} has no omega_meas column; "
                     "omega_meas stays 0")
        self._evaluate(self._t0)

    def _evaluate(self, t):
        self.T_meas = self._record.torque(t)
        self.omega_meas = self._record.omega(t)

    def step(self, t, dt):
        self._evaluate(t + dt)

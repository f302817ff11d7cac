"""GasForce and TorqueReplay FMUs: build, validate, drive through fmpy, compare with the
physics modules called directly, and check that bad parameters fail with a named message."""
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import calloc, extract, free, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,  # noqa: E402
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu  # noqa: E402

from cosimshaft.fmubuild.native import load_definition  # noqa: E402
from cosimshaft.fmubuild.pyfmu import build_python_fmu  # noqa: E402
from cosimshaft.physics.gas_force import CylinderGas, GasTable, IndicatorCycle, slider_crank  # noqa: E402
from cosimshaft.physics.torque_record import TorqueRecord  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GAS_DEFINITION = ROOT / "fmus" / "gas_force" / "model.py"
REPLAY_SCRIPT = ROOT / "fmus" / "torque_replay" / "torque_replay_fmu.py"
NOT_OK = (3, 4)  # fmi2Error or fmi2Fatal (pythonfmu reports init failures as fatal)
OMEGA = 1486 * 2 * math.pi / 60
CONROD = 0.30

RECORD = ("# synthetic coupling torque\n"
          "time [s], T_meas [N.m], omega_meas [rpm]\n"
          + "".join(f"{t:.6g}, {1500 + 400 * math.sin(2 * math.pi * 24.77 * t):.9g}, "
                    f"{1486 + 2 * math.cos(2 * math.pi * 24.77 * t):.9g}\n"
                    for t in np.arange(0, 0.1 + 1e-12, 0.001)))


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    rec = out / "bundled_record.csv"
    rec.write_text(RECORD)
    gas = load_definition(GAS_DEFINITION).build_fmu(out)
    # the record travels in the replay FMU's resources (file lookup falls back to them)
    replay = build_python_fmu(REPLAY_SCRIPT, out / "replay", project_files=[rec])
    return {"gas": gas, "replay": replay, "dir": out}


# Instances are freed with fmi2FreeInstance only and their binaries stay loaded for the
# rest of the process (all instances of an FMU share one extracted copy; a pythonfmu
# binary embeds calls into the running interpreter). The callbacks stay referenced here.
_KEEP = []
_UNZIPPED = {}


class Slave:
    """fmpy FMU2Slave with a log capture and name-based access."""

    def __init__(self, fmu, name="inst"):
        fmu = str(fmu)
        self.md = read_model_description(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        if fmu not in _UNZIPPED:
            # one directory per process: overwriting a loaded binary crashes its user
            _UNZIPPED[fmu] = extract(fmu, f"{Path(fmu).with_suffix('')}_unzipped_{os.getpid()}")
        self.log = []
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(self._logger)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=_UNZIPPED[fmu],
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=True)
        _KEEP.append(self)

    def _logger(self, env, instance, status, category, message):
        self.log.append((status, message.decode() if message else ""))

    def messages(self):
        return " | ".join(m for _, m in self.log)

    def set(self, **values):
        for k, v in values.items():
            if isinstance(v, str):
                self.fmu.setString([self.vr[k]], [v])
            else:
                self.fmu.setReal([self.vr[k]], [float(v)])

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def init(self, start=0.0, **params):
        self.fmu.setupExperiment(startTime=start)
        self.set(**params)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def close(self, terminate=True):
        if terminate:
            try:
                self.fmu.terminate()
            except FMICallException:
                pass
        self.fmu.fmi2FreeInstance(self.fmu.component)


def status_of(exc: FMICallException) -> int:
    return int(exc.status)


def failed_init(fmu, params, cwd):
    """(status, log) of an initialisation with ``params`` run in ``cwd`` (0: it succeeded)."""
    old = os.getcwd()
    os.chdir(cwd)
    try:
        s = Slave(fmu)
        try:
            s.init(**params)
            return 0, s.messages()
        except FMICallException as exc:
            return status_of(exc), s.messages()
        finally:
            s.close()
    finally:
        os.chdir(old)


# ---- build and validate ----------------------------------------------------------------
def test_validate_both(fmus):
    for key in ("gas", "replay"):
        assert validate_fmu(str(fmus[key])) == [], key
    md = read_model_description(str(fmus["gas"]))
    v = {x.name: x for x in md.modelVariables}
    assert md.coSimulation.modelIdentifier == "GasForce"
    assert v["F_gas_3"].unit == "N" and v["F_gas_3"].displayUnit == "kN"
    assert v["p_he_1"].displayUnit == "bar" and v["theta_4"].displayUnit == "deg"
    assert v["Ps_2"].variability == "tunable" and v["Pd_4"].variability == "tunable"
    assert float(v["stroke"].start) == pytest.approx(0.0889) and v["mode"].type == "String"
    assert all(x.description for x in md.modelVariables)
    assert md.defaultExperiment.stopTime == "0.5" and md.defaultExperiment.stepSize == "0.0001"
    md2 = read_model_description(str(fmus["replay"]))
    v2 = {x.name: x for x in md2.modelVariables}
    assert v2["T_meas"].displayUnit == "kN.m" and v2["omega_meas"].displayUnit == "rpm"
    assert "0 when the record has no" in v2["omega_meas"].description


# ---- GasForce ---------------------------------------------------------------------------
def _kinematics(t, stroke=0.0889):
    """theta_i, x_i for four throws 90 deg apart (reference slider crank)."""
    phase = np.array([0.0, 0.5, 1.0, 1.5]) * math.pi
    th = OMEGA * np.asarray(t)[..., None] + phase
    x, _ = slider_crank(th, stroke, CONROD)
    return th, x


def test_gas_indicator_matches_physics_and_timing(fmus, tmp_path):
    # Reference: IndicatorCycle called directly with the same per-cylinder parameters.
    params = dict(stroke=0.095, bore_2=0.16, Pd_3=3.0e6, Ps_4=0.8e6, clearance_he_1=0.12,
                  n_expansion=1.2)
    s = Slave(fmus["gas"])
    s.init(**params)
    common = dict(stroke=0.095, n_expansion=1.2)
    ref = IndicatorCycle([CylinderGas(clearance_he=0.12, **common),
                          CylinderGas(bore=0.16, **common), CylinderGas(Pd=3.0e6, **common),
                          CylinderGas(Ps=0.8e6, **common)])
    dt = 1e-4
    names_in = [f"theta_{i}" for i in range(1, 5)] + [f"x_{i}" for i in range(1, 5)]
    vr_in = [s.vr[n] for n in names_in]
    names_out = ([f"F_gas_{i}" for i in range(1, 5)] + [f"p_he_{i}" for i in range(1, 5)]
                 + [f"p_ce_{i}" for i in range(1, 5)])
    vr_out = [s.vr[n] for n in names_out]
    n = int(round(0.05 / dt))  # > one revolution (40.4 ms)
    got = np.empty((n, 12))
    want = np.empty((n, 12))
    step_time = 0.0
    for k in range(n):
        t = k * dt
        th, x = _kinematics(t, 0.095)
        s.fmu.setReal(vr_in, list(th) + list(x))
        t0 = time.perf_counter()
        s.fmu.doStep(t, dt)
        step_time += time.perf_counter() - t0
        got[k] = s.fmu.getReal(vr_out)
        F, he, ce = ref.force(th, x)
        want[k] = np.concatenate([F, he, ce])
    s.close()
    np.testing.assert_allclose(got[:, 4:], want[:, 4:], rtol=1e-12)
    np.testing.assert_allclose(got[:, :4], want[:, :4], rtol=1e-9, atol=1e-6)
    # the cycle is exercised: pressures reach both lines of cylinder 3
    assert want[:, 6].max() == pytest.approx(3.0e6 * 1.04) and want[:, 6].min() == pytest.approx(0.97e6)
    print(f"GasForce doStep: {1e6 * step_time / n:.1f} us per call")


def test_gas_tunable_pressures_between_steps(fmus, tmp_path):
    # Reference: IndicatorCycle rebuilt with the new discharge pressure.
    s = Slave(fmus["gas"])
    s.init()
    th, x = _kinematics(0.03)
    s.set(**{f"theta_{i}": th[i - 1] for i in range(1, 5)}, **{f"x_{i}": x[i - 1] for i in range(1, 5)})
    s.fmu.doStep(0.0, 1e-4)
    before = s.get("p_he_1", "p_ce_1", "p_he_2", "p_ce_2")
    s.set(Pd_1=2.0e6, Ps_2=1.2e6)
    s.fmu.doStep(1e-4, 1e-4)
    after = s.get("p_he_1", "p_ce_1", "p_he_2", "p_ce_2", "F_gas_1")
    ref = IndicatorCycle([CylinderGas(Pd=2.0e6), CylinderGas(Ps=1.2e6), CylinderGas(), CylinderGas()])
    F, he, ce = ref.force(th, x)
    np.testing.assert_allclose(after, [he[0], ce[0], he[1], ce[1], F[0]], rtol=1e-12)
    assert not np.allclose(before, after[:4])
    # an invalid change at run time makes the step fail, naming the parameter
    s.set(Pd_3=0.5e6)
    with pytest.raises(FMICallException) as exc:
        s.fmu.doStep(2e-4, 1e-4)
    assert status_of(exc.value) in (2, 3, 4)  # discard / error / fatal: anything but OK
    assert "Pd_3" in s.messages()
    s.close()


def _gas_table(path):
    th = np.arange(0, 360, 5.0)
    rad = np.radians(th)
    cols = {}
    for i in range(1, 5):
        cols[f"p_he_{i} [bar]"] = 17 + 8 * np.sin(rad + 0.2 * i)
        cols[f"p_ce_{i} [bar]"] = 16 - 7 * np.sin(rad - 0.1 * i)
    lines = ["theta_deg," + ",".join(cols)]
    lines += [",".join([f"{a:g}"] + [f"{cols[c][k]:.12g}" for c in cols]) for k, a in enumerate(th)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_gas_table_mode_matches_physics(fmus, tmp_path, monkeypatch):
    # Reference: GasTable read directly from the same file, eq. (10) with hand areas.
    tab_file = _gas_table(tmp_path / "indicator.csv")
    monkeypatch.chdir(tmp_path)  # relative table_file resolves against the working directory
    s = Slave(fmus["gas"])
    s.init(mode="table", table_file="indicator.csv", bore_3=0.15)
    tab = GasTable.from_csv(tab_file, n_cylinders=4)
    A_he = np.array([math.pi * b ** 2 / 4 for b in (0.145, 0.145, 0.15, 0.145)])
    A_ce = A_he - math.pi * 0.045 ** 2 / 4
    for k in range(60):
        t = k * 7e-4
        th, x = _kinematics(t)
        s.set(**{f"theta_{i}": th[i - 1] for i in range(1, 5)})
        s.fmu.doStep(t, 7e-4)
        got = s.get(*[f"{n}_{i}" for n in ("F_gas", "p_he", "p_ce") for i in range(1, 5)])
        he, ce = tab.pressures(th)
        want = np.concatenate([ce * A_ce - he * A_he, he, ce])
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-6)
    s.close()


def test_gas_simulate_fmu_with_input(fmus, tmp_path):
    # Reference: the physics at the input values; fmpy sets the input at t and the output
    # recorded at t + dt (after the step, before the next input) is the response to it.
    dt = 2e-4
    t = np.arange(0, 0.02 + dt / 2, dt)
    th, x = _kinematics(t)
    fields = [("time", float)] + [(f"theta_{i}", float) for i in range(1, 5)] + [(f"x_{i}", float) for i in range(1, 5)]
    inp = np.zeros(t.size, dtype=fields)
    inp["time"] = t
    for i in range(4):
        inp[f"theta_{i + 1}"] = th[:, i]
        inp[f"x_{i + 1}"] = x[:, i]
    s = Slave(fmus["gas"])
    res = simulate_fmu(str(fmus["gas"]), input=inp, stop_time=0.02, step_size=dt,
                       output_interval=dt, start_values={"Pd_2": 2.8e6}, fmu_instance=s.fmu,
                       terminate=False)
    s.close()
    ref = IndicatorCycle([CylinderGas(), CylinderGas(Pd=2.8e6), CylinderGas(), CylinderGas()])
    F, _, _ = ref.force(th, x)
    np.testing.assert_allclose(res["F_gas_2"][1:], F[:-1, 1], rtol=1e-6, atol=1e-3)


@pytest.mark.parametrize("params, names", [
    ({"Pd_2": 0.9e6}, ["Pd_2", "Ps"]),
    ({"mode": "polytropic"}, ["mode", "indicator, table"]),
    ({"mode": "table", "table_file": "no_such_table.csv"}, ["table_file", "no_such_table.csv"]),
    ({"d_rod_1": 0.2}, ["d_rod_1"]),
    ({"loss_suction": 1.0}, ["loss_suction"]),
])
def test_gas_bad_parameters(fmus, tmp_path, params, names):
    status, msg = failed_init(fmus["gas"], params, tmp_path)
    assert status in NOT_OK
    for n in names:
        assert n in msg, msg


def test_gas_bad_table_file_names_line(fmus, tmp_path):
    bad = tmp_path / "broken_table.csv"
    _gas_table(bad)
    lines = bad.read_text().splitlines()
    lines[3] = lines[3].replace(lines[3].split(",")[4], "oops", 1)
    bad.write_text("\n".join(lines) + "\n")
    status, msg = failed_init(fmus["gas"], {"mode": "table", "table_file": str(bad)}, tmp_path)
    assert status in NOT_OK
    assert "table_file" in msg and "broken_table.csv, line 4" in msg, msg


# ---- GasForce table mode: the native reader against GasTable.from_csv -------------------
def _table_text(theta, units=("bar", "bar"), header_extra="", row_extra=None, bom=False, comment=True):
    """A valid table over ``theta`` [deg] (smooth periodic pressures; ``units`` of p_he, p_ce)."""
    scale = {"Pa": 1.0, "kPa": 1e-3, "bar": 1e-5, "MPa": 1e-6}
    rad = np.radians(np.asarray(theta, dtype=float))
    cols = []
    for i in range(1, 5):
        cols.append((f"p_he_{i} [{units[0]}]", (17e5 + 8e5 * np.sin(rad + 0.2 * i) + 1e5 * np.cos(3 * rad)) * scale[units[0]]))
        cols.append((f"p_ce_{i} [{units[1]}]", (16e5 - 7e5 * np.sin(rad - 0.1 * i)) * scale[units[1]]))
    head = "theta_deg [deg], " + ", ".join(n for n, _ in cols) + header_extra
    rows = [", ".join([f"{a:.10g}"] + [f"{v[k]:.15g}" for _, v in cols]) + (row_extra or "")
            for k, a in enumerate(theta)]
    text = ("# measured indicator diagrams\n\n" if comment else "") + head + "\n" + "\n".join(rows) + "\n"
    return ("\ufeff" if bom else "") + text


def _with_row(text, theta, edit):
    """``text`` with the data row of angle ``theta`` replaced by ``edit(cells)``."""
    lines = text.split("\n")
    k = next(k for k, line in enumerate(lines) if line.startswith(f"{theta:g}, "))
    lines[k] = ", ".join(edit(lines[k].split(", ")))
    return "\n".join(lines)


def _cell(j, value):
    return lambda cells: cells[:j] + [value] + cells[j + 1:]


_T = np.arange(0.0, 360.0, 10.0)
_GOOD = _table_text(_T)                 # line 1 comment, 2 blank, 3 header, 4.. rows (theta 0, 10, ...)
BAD_TABLES = {
    "header cell": _GOOD.replace("p_he_2 [bar]", "p he_2 [bar]"),
    "duplicate column": _GOOD.replace("p_ce_4 [bar]", "p_he_1 [bar]"),
    "pressure unit": _GOOD.replace("p_ce_3 [bar]", "p_ce_3 [psi]"),
    "angle unit": _GOOD.replace("theta_deg [deg]", "theta_deg [rad]"),
    "case of theta": _GOOD.replace("theta_deg [deg]", "Theta_deg"),
    "too few cells": _with_row(_GOOD, 20, lambda cells: cells[:-1]),
    "too many cells": _with_row(_GOOD, 30, lambda cells: cells + ["1.0"]),
    "empty cell": _with_row(_GOOD, 40, _cell(1, "")),
    "NA cell": _with_row(_GOOD, 50, _cell(2, "NA")),
    "text cell": _with_row(_GOOD, 60, _cell(3, "oops")),
    "infinite cell": _with_row(_GOOD, 70, _cell(4, "inf")),
    "no header": "# nothing but a comment\n\n",
    "missing column": _GOOD.replace(", p_ce_3 [bar]", ", extra"),
    "two rows": "\n".join(_GOOD.split("\n")[:5]) + "\n",
    "angle not increasing": _with_row(_GOOD, 80, _cell(0, "65")),
    "span over 360": _GOOD + ", ".join(["365"] + _GOOD.split("\n")[4].split(", ")[1:]) + "\n",
    "negative pressure": _with_row(_GOOD, 90, _cell(5, "-1.5")),
    "closing row differs": _GOOD + ", ".join(["360"] + ["1.0"] * 8) + "\n",
    "two distinct angles": "theta_deg, " + ", ".join(f"p_he_{i}, p_ce_{i}" for i in range(1, 5)) + "\n"
                           + "0, " + ", ".join(["1e6"] * 8) + "\n180, " + ", ".join(["2e6"] * 8) + "\n"
                           + "360, " + ", ".join(["1e6"] * 8) + "\n",
}


def _python_message(path) -> str:
    with pytest.raises(ValueError) as exc:
        GasTable.from_csv(path, n_cylinders=4)
    return str(exc.value)


@pytest.mark.parametrize("case", sorted(BAD_TABLES))
def test_gas_table_reader_refuses_what_python_refuses_with_its_message(fmus, tmp_path, case):
    # Reference: GasTable.from_csv's message on the same file, word for word.
    path = tmp_path / f"{case.replace(' ', '_')}.csv"
    text = BAD_TABLES[case]
    path.write_text(text)
    want = _python_message(path)
    status, msg = failed_init(fmus["gas"], {"mode": "table", "table_file": str(path)}, tmp_path)
    assert status in NOT_OK
    assert "parameter table_file: cannot use gas pressure table: " + want in msg, (want, msg)


def test_gas_table_reader_refuses_a_missing_and_a_non_utf8_file(fmus, tmp_path):
    missing = tmp_path / "nowhere.csv"
    want = _python_message(missing)
    status, msg = failed_init(fmus["gas"], {"mode": "table", "table_file": str(missing)}, tmp_path)
    assert status in NOT_OK and want in msg, (want, msg)
    latin = tmp_path / "latin1.csv"
    latin.write_bytes(_GOOD.replace("# measured", "# gemessen bei 20 \u00b0C:").encode("latin-1"))
    assert "not UTF-8 text" in _python_message(latin)
    status, msg = failed_init(fmus["gas"], {"mode": "table", "table_file": str(latin)}, tmp_path)
    assert status in NOT_OK and "latin1.csv: gas pressure table file is not UTF-8 text (line 1)" in msg, msg


@pytest.mark.parametrize("variant", ["uniform bar", "BOM, units, extra column, closing row", "non-uniform from -30 deg"])
def test_gas_table_native_spline_equals_scipy(fmus, tmp_path, variant):
    # Reference: GasTable (scipy CubicSpline, bc_type="periodic") on the same file, at
    # angles over three revolutions, negative ones included.
    if variant == "uniform bar":
        text = _table_text(_T)
    elif variant.startswith("BOM"):
        text = _table_text(np.append(np.arange(0.0, 360.0, 7.5), 360.0), units=("kPa", "MPa"),
                           header_extra=", T_suction [K]", row_extra=", 300", bom=True)
        first = text.split("\n")[3]
        last = ", ".join(["360"] + first.split(", ")[1:])
        text = text.replace(text.split("\n")[-2], last)   # closing row = first row
    else:
        rng = np.random.default_rng(7)
        text = _table_text(np.sort(rng.uniform(-30.0, 329.0, 90)), units=("Pa", "bar"), comment=False)
    path = tmp_path / "table.csv"
    path.write_text(text)
    tab = GasTable.from_csv(path, n_cylinders=4)
    s = Slave(fmus["gas"])
    s.init(mode="table", table_file=str(path))
    vr_in = [s.vr[f"theta_{i}"] for i in range(1, 5)]
    names = [f"p_{e}_{i}" for e in ("he", "ce") for i in range(1, 5)]
    worst = 0.0
    for k, base in enumerate(np.linspace(-2 * math.pi, 4 * math.pi, 401)):
        th = base + np.array([0.0, 0.5, 1.0, 1.5]) * math.pi + 1e-3 * k
        s.fmu.setReal(vr_in, list(th))
        got = np.array(s.get(*names))
        he, ce = tab.pressures(th)
        want = np.concatenate([he, ce])
        worst = max(worst, float(np.max(np.abs(got - want) / np.abs(want))))
    s.close()
    assert worst < 1e-10, worst


def test_gas_table_found_in_the_resources_of_an_fmu_unzipped_under_an_awkward_path(fmus, tmp_path):
    # The host hands the resources folder as a file URI (spaces, %, non-ASCII escaped);
    # a relative table_file not in the working directory is looked up there.
    folder = tmp_path / "an FMU 100% unzipped \u00e9"
    extract(str(fmus["gas"]), str(folder))
    (folder / "resources").mkdir(exist_ok=True)
    (folder / "resources" / "diagram.csv").write_text(_GOOD)
    md = read_model_description(str(fmus["gas"]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    log = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: log.append(msg.decode()))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier="GasForce", instanceName="res")
    fmu.instantiate(callbacks=cb)
    _KEEP.append((fmu, cb))
    old = os.getcwd()
    os.chdir(tmp_path)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.setString([vr["mode"], vr["table_file"]], ["table", "diagram.csv"])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
    finally:
        os.chdir(old)
    fmu.setReal([vr["theta_1"]], [0.3])
    got = fmu.getReal([vr["p_he_1"]])[0]
    fmu.fmi2FreeInstance(fmu.component)
    assert got == pytest.approx(float(GasTable.from_csv(folder / "resources" / "diagram.csv").pressures(
        np.array([0.3, 0.0, 0.0, 0.0]))[0][0]), rel=1e-10), log


# ---- TorqueReplay -----------------------------------------------------------------------
def _replay(fmus, tmp_path, steps, dt, **params):
    s = Slave(fmus["replay"])
    s.init(**params)
    out = [s.get("T_meas", "omega_meas")]
    for k in range(steps):
        s.fmu.doStep(k * dt, dt)
        out.append(s.get("T_meas", "omega_meas"))
    return s, np.array(out)


@pytest.mark.parametrize("interp", ["linear", "cubic", "hold"])
def test_replay_matches_record(fmus, tmp_path, monkeypatch, interp):
    # Reference: TorqueRecord evaluated directly at the step end times.
    rec_path = tmp_path / "coupling.csv"
    rec_path.write_text(RECORD)
    monkeypatch.chdir(tmp_path)
    dt = 3.7e-4
    s, out = _replay(fmus, tmp_path, 300, dt, file="coupling.csv", interpolation=interp,
                     time_offset=0.01, end="repeat")
    s.close()
    rec = TorqueRecord.from_csv(rec_path, interpolation=interp, time_offset=0.01, end="repeat")
    t = np.arange(301) * dt
    np.testing.assert_allclose(out[:, 0], rec.torque(t), rtol=1e-12)
    np.testing.assert_allclose(out[:, 1], rec.omega(t), rtol=1e-12)
    assert out[:, 1].mean() == pytest.approx(1486 * 2 * math.pi / 60, rel=1e-3)


def test_replay_file_from_resources_and_no_omega(fmus, tmp_path, monkeypatch):
    # the bundled record is not in the working directory: found in the FMU resources
    monkeypatch.chdir(tmp_path)
    s, out = _replay(fmus, tmp_path, 10, 1e-3, file="bundled_record.csv")
    s.close()
    rec = TorqueRecord.from_csv(fmus["dir"] / "bundled_record.csv")
    np.testing.assert_allclose(out[:, 0], rec.torque(np.arange(11) * 1e-3), rtol=1e-12)
    (tmp_path / "t_only.csv").write_text("time,T_meas [kN.m]\n0,1\n1,3\n")
    s, out = _replay(fmus, tmp_path, 4, 0.25, file="t_only.csv")
    s.close()
    np.testing.assert_allclose(out[:, 0], [1000, 1500, 2000, 2500, 3000])
    np.testing.assert_array_equal(out[:, 1], 0.0)


def test_replay_end_error_names_time(fmus, tmp_path):
    rec = tmp_path / "short.csv"
    rec.write_text("time,T_meas\n0,1\n0.01,2\n")
    s = Slave(fmus["replay"])
    s.init(file=str(rec), end="error")
    s.fmu.doStep(0.0, 0.004)
    s.fmu.doStep(0.004, 0.004)
    with pytest.raises(FMICallException) as exc:
        s.fmu.doStep(0.008, 0.004)
    assert status_of(exc.value) in (2, 3, 4)
    msg = s.messages()
    assert "0.012 s" in msg and "past the end" in msg and "length 0.01 s" in msg, msg
    s.close()


@pytest.mark.parametrize("params, names", [
    ({"file": "missing_record.csv"}, ["file", "missing_record.csv"]),
    ({"file": ""}, ["file"]),
    ({"file": "bundled_record.csv", "interpolation": "quadratic"}, ["interpolation", "linear | cubic | hold"]),
    ({"file": "bundled_record.csv", "end": "loop"}, ["end", "hold | repeat | error"]),
    ({"file": "bundled_record.csv", "end": "error", "time_offset": 0.5}, ["time_offset"]),
])
def test_replay_bad_parameters(fmus, tmp_path, params, names):
    status, msg = failed_init(fmus["replay"], params, tmp_path)
    assert status in NOT_OK
    for n in names:
        assert n in msg, msg


def test_replay_bad_record_names_line(fmus, tmp_path):
    bad = tmp_path / "bad_rec.csv"
    bad.write_text("time,T_meas\n0,1\n0.1,2\n0.1,3\n")
    status, msg = failed_init(fmus["replay"], {"file": str(bad)}, tmp_path)
    assert status in NOT_OK
    assert "file" in msg and "bad_rec.csv, line 4" in msg, msg

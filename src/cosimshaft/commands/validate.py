"""``cosimshaft validate [--record FILE.csv] [--scenario S] [--fmus DIR] [--out DIR]
[--align time|angle] [--stop-time S]``: the simulated motor-end coupling torque against a
torque record, as the paper's field test compares them (§5.2).

The scenario (default: the embedded default) runs with a TorqueReplay FMU added that plays
the record next to the crank train, its end placed at the run's end (the CSV is read once,
here: the FMU gets the rows it plays in binary form); the played record is
aligned with ``crank.T_motor_end`` by time or by crank angle and compared over the last
whole revolutions of the run's second half (at most --revolutions). Prints and writes ``validation.json``
(max-amplitude and mean-speed errors as the paper defines them, RMS error, per-order
amplitude errors), ``validation_overlay.png``, ``validation_spectrum.png``,
``validation_aligned.csv`` (the two traces on the common axis), the run's ``results.csv``
and its ``report.html`` (the figures of ``cosimshaft run``, with the ``summary.json`` and
``scenario.json`` it is rebuilt from). Without --record the shipped *synthetic* sample is used (it is not a
measurement: see its header). Record format: README, "Validation against a measured
torque record".
"""
from __future__ import annotations

import json
import math
import tempfile
from functools import partial
from pathlib import Path

import numpy as np

from cosimshaft.commands import DEFAULT_FMU_DIR, MACHINE_HELP, error, plain_help

#: the sample record shipped with the package (synthetic: see its header)
SAMPLE_RECORD = Path(__file__).resolve().parents[1] / "data" / "records" / "synthetic_torque_record.csv"
T_SIM = "T_motor_end"       # the crank train's coupling torque at the motor end
ANGLE_SIM = "theta_1"       # crank angle of throw 1 [rad]
OMEGA_SIM = "omegaj_1"      # crankshaft speed at the coupling-side journal [rad/s]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "validate", help="compare the simulated motor-end torque with a torque record (CSV)",
        description=plain_help(__doc__.split("\n\n", 1)[1]))
    p.add_argument("--record", help="torque record CSV (default: the shipped synthetic sample)")
    p.add_argument("--scenario", help="scenario .toml/.ssp or embedded name (default: default)")
    p.add_argument("--machine", help=MACHINE_HELP)
    p.add_argument("--fmus", default=None, help="folder of built FMUs (default build/fmus)")
    p.add_argument("--out", default="out/validation", help="output folder (default out/validation)")
    p.add_argument("--align", choices=("time", "angle"), default="angle",
                   help="align by time or by crank angle (default angle: immune to a speed offset)")
    p.add_argument("--stop-time", type=float, default=None, help="override the run's stop time [s]")
    p.add_argument("--revolutions", type=int, default=10, help="revolutions compared, at most (default 10)")
    p.add_argument("--orders", type=int, default=12, help="highest order in the spectra (default 12)")
    p.add_argument("--json", action="store_true", help="print validation.json instead of the text report")
    p.set_defaults(fn=run)


_err = partial(error, command="validate")


def _component(system, fmu: str) -> str | None:
    return next((n for n, c in system.components.items() if Path(str(c.fmu)).stem == fmu), None)


def _nominal_speed(system) -> float:
    """The scenario's set speed [rad/s] (MotorDrive rpm_set, its default 1486 rpm)."""
    motor = _component(system, "MotorDrive")
    rpm = 1486.0 if motor is None else float(system.components[motor].parameters.get("rpm_set", 1486.0))
    return rpm * math.pi / 30.0


def _played_rows_file(record, folder: Path, tau0: float, tau1: float) -> Path:
    """Write the rows of ``record`` that a replay from record time ``tau0`` to ``tau1``
    plays in the record's binary form, for the TorqueReplay FMU.

    The FMU then reads the numbers parsed here instead of parsing the CSV a second time,
    and builds its splines over the played stretch (with the margin that keeps them the
    whole record's there, ``TorqueRecord.rows_covering``) instead of the whole record.
    Measured, 2 million rows (a 56 MB file): the command's peak memory 9.3x the file
    before, 1.4x with this and the columns released for the run.

    Parameters
    ----------
    record : TorqueRecord
        The record as read.
    folder : Path
        Where the file goes (a temporary folder of the run).
    tau0, tau1 : float
        Record times [s] of the run's start and end (simulation time - time offset).

    Returns
    -------
    Path
        The ``.npz`` file written.
    """
    return record.save_npz(folder / "played_record.npz", record.rows_covering(tau0, tau1))


def _record_path(a) -> Path:
    """The record file: ``--record``, or the shipped synthetic sample (said so on stdout)."""
    if a.record is not None:
        return Path(a.record)
    print(f"no --record given: using the shipped SYNTHETIC sample {SAMPLE_RECORD.name} "
          "(model-generated, not a measurement)")
    return SAMPLE_RECORD


def _replay_name(system) -> str:
    """A component name for the TorqueReplay: ``replay``, with ``_`` appended until free."""
    replay = "replay"
    while replay in system.components:
        replay += "_"
    return replay


def _fmu_dir(a, system) -> Path:
    """Where the FMUs are: the system's own (read from an SSP), else --fmus or the default."""
    fmu_dir = Path(a.fmus) if a.fmus else DEFAULT_FMU_DIR
    if getattr(system, "fmu_dir", None):
        fmu_dir = system.fmu_dir
    return fmu_dir


def _compare_with_record(a, result, sim, replay: str, summary, offset0: float):
    """The simulated trace ``sim`` against the record as the replay played it.

    Returns
    -------
    (Comparison, str)
        The comparison and where the record's mean speed comes from.

    Raises
    ------
    ValueError
        The units do not fit the run, the record plays for less than two samples, or the
        comparison is impossible (:class:`~cosimshaft.analysis.validation.ValidationError`).
    """
    from cosimshaft.analysis import validation as va

    t = result.time
    va.check_units(summary, float(np.mean(sim.omega)), float(np.mean(sim.torque)))
    played = (t >= summary.t_first + offset0 - 1e-9) & (t <= summary.t_last + offset0 + 1e-9)
    if np.count_nonzero(played) < 2:
        raise va.ValidationError(f"the record ({summary.duration:.6g} s) plays for less than two "
                                 "samples of the run")
    T_p = result[f"{replay}.T_meas"][played]
    if summary.has_omega:
        omega_p, speed_source = result[f"{replay}.omega_meas"][played], "omega_meas column"
    else:
        omega_p = va.estimate_speed(t[played], T_p, float(np.mean(sim.omega)))
        speed_source = "torque periodicity (the record has no omega_meas column)"
    rec = va.Trace(t[played], T_p, omega_p)
    cmp = va.compare(rec=rec, sim=sim, align=a.align, n_rev=a.revolutions, max_order=a.orders)
    return cmp, speed_source


def _report(a, path: Path, summary, system, crank: str, replay: str, speed_source: str,
            offset0: float, cmp) -> dict:
    """The contents of ``validation.json`` (without its ``files``)."""
    from cosimshaft.analysis import validation as va

    delay_s = cmp.delay if a.align == "time" else cmp.delay / cmp.omega_mean_sim
    return {
        "record": str(path),
        "record_synthetic": any("synthetic" in c.lower() for c in summary.comments),
        "record_samples": summary.samples,
        "record_span_s": [summary.t_first, summary.t_last],
        "record_sample_rate_hz": 1.0 / summary.interval_median,
        "scenario": system.name,
        "stop_time_s": system.experiment.stop_time,
        "compared": f"{crank}.{T_SIM} against {replay}.T_meas",
        "mean_speed_source": speed_source,
        # the TorqueReplay time_offset that overlays the record (time alignment; for
        # angle alignment the equivalent at the mean simulated speed)
        "time_offset_s": offset0 - delay_s,
        **cmp.as_dict(),
        "paper": {"max_amplitude_error_pct": va.PAPER["max_amplitude_error_pct"],
                  "mean_speed_error_pct": va.PAPER["mean_speed_error_pct"],
                  "definition": "max-amplitude error (max|T_sim| - max|T_meas|)/max|T_meas| "
                                "(§5.2: 3674.22 vs 3971.81 N·m); mean-speed error "
                                "(mean ω_sim - mean ω_meas)/mean ω_meas"},
    }


def _run_report(result, system, out: Path) -> list[Path]:
    """The simulated run's ``report.html`` (the figures of ``cosimshaft run``), with the
    ``summary.json`` and ``scenario.json`` that ``cosimshaft report`` rebuilds it from;
    none when the run has no ``crank.*`` train to summarise."""
    from cosimshaft.analysis.run_report import write_run_report
    from cosimshaft.analysis.summary import has_train, summarize
    from cosimshaft.commands.report import write_scenario

    if not has_train(result):
        return []
    summary = summarize(result, system.name, system=system)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return [out / "summary.json", write_scenario(system, out), write_run_report(result, summary, system, out)]


def _write_outputs(a, out: Path, cmp, rep: dict, extra=()) -> None:
    """The two plots, ``validation_aligned.csv`` and ``validation.json`` in ``out``;
    ``rep`` gets the list of the files (its ``files``, ``extra`` included) first."""
    from cosimshaft.analysis import validation as va

    label = "synthetic record" if rep["record_synthetic"] else "record"
    files = [va.plot_overlay(out / "validation_overlay.png", cmp, label),
             va.plot_spectrum(out / "validation_spectrum.png", cmp, label)]
    aligned = out / "validation_aligned.csv"
    axis = "time [s]" if a.align == "time" else "crank_angle [deg]"
    x = cmp.x if a.align == "time" else np.degrees(cmp.x)
    np.savetxt(aligned, np.column_stack([x, cmp.T_sim, cmp.T_meas]), delimiter=",", fmt="%.12g",
               header=f"{axis},T_sim [N.m],T_meas [N.m]", comments="")
    rep["files"] = [str(f) for f in files] + [str(aligned), str(out / "results.csv"),
                                              str(out / "validation.json")] + [str(f) for f in extra]
    (out / "validation.json").write_text(json.dumps(rep, indent=2) + "\n")


def run(a) -> int:
    from cosimshaft.analysis import validation as va
    from cosimshaft.cosim.master import Master
    from cosimshaft.cosim.scenarios import load_system
    from cosimshaft.physics.torque_record import TorqueRecord

    if a.revolutions < 1:
        return _err(f"--revolutions {a.revolutions}: must be >= 1")
    if a.orders < 1:
        return _err(f"--orders {a.orders}: must be >= 1")
    path = _record_path(a)
    # the record is read (once: the replay gets the parsed rows) and checked before anything runs
    try:
        record = TorqueRecord.from_csv(path)
    except ValueError as exc:
        return _err(exc)
    summary = record.summary()

    system = load_system(a.scenario, a.machine)
    if a.stop_time is not None:
        system.experiment.stop_time = a.stop_time
    crank = _component(system, "CrankTrain")
    if crank is None:
        return _err(f"scenario {system.name!r} has no CrankTrain component to compare with")
    try:
        va.check_units(summary, _nominal_speed(system))
    except ValueError as exc:
        return _err(exc)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    # the record plays next to the crank train, its end at the run's end (coarse placement)
    ex = system.experiment
    offset0 = ex.stop_time - summary.t_last
    replay = _replay_name(system)
    fmu_dir = _fmu_dir(a, system)
    with tempfile.TemporaryDirectory(prefix="cosimshaft_replay_") as work:
        played_file = _played_rows_file(record, Path(work), ex.start_time - offset0,
                                        ex.stop_time - offset0)
        del record      # from here on the summary serves: the columns' memory is released
        system.add(replay, "TorqueReplay", file=str(played_file), interpolation="cubic",
                   end="hold", time_offset=offset0)
        result = Master(system, fmu_dir).run(out / "results.csv")

    sim = va.Trace(result.time, result[f"{crank}.{T_SIM}"], result[f"{crank}.{OMEGA_SIM}"],
                   result[f"{crank}.{ANGLE_SIM}"])
    try:
        cmp, speed_source = _compare_with_record(a, result, sim, replay, summary, offset0)
    except ValueError as exc:
        return _err(f"{exc} (results of the run in {out / 'results.csv'})")
    rep = _report(a, path, summary, system, crank, replay, speed_source, offset0, cmp)
    _write_outputs(a, out, cmp, rep, extra=_run_report(result, system, out))
    if a.json:
        print(json.dumps(rep, indent=2))
    else:
        print(va.format_text(rep))
    return 0

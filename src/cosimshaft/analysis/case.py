r"""All metrics of one run, as the study and the sweeps use them.

:func:`case_metrics` is the one entry point: it takes a finished run (the
:class:`~cosimshaft.cosim.results.Result` and the :class:`~cosimshaft.cosim.system.System`
it ran) and returns a flat dict of floats in SI units. :func:`case_details` returns the
same numbers plus per-throw/journal/fillet breakdowns and the arrays the plots need.
"""
from __future__ import annotations

import math

import numpy as np

from . import journal, metrics, piston, stress, torsion, window

#: keys of :func:`case_metrics`, with units
METRIC_UNITS = {
    "peak_T_motor_end": "N·m", "peak_T_crank_end": "N·m", "lag_rate": "-", "lag_rate_rev2": "-", "zeta": "-",
    "angular_amplitude": "rad", "max_x_err": "m", "max_v_err": "m/s", "max_a_err": "m/s²",
    "max_rub": "m", "peak_stress": "Pa", "resonance_count": "-",
}


class CaseError(ValueError):
    """The run cannot be analysed (names what is missing)."""


def crank_name(system) -> str:
    """Name of the system's (single) CrankTrain component, the prefix of its outputs."""
    names = [n for n, c in system.components.items() if c.fmu == "CrankTrain"]
    if len(names) != 1:
        raise CaseError(f"system {system.name!r} has {len(names)} CrankTrain components; need exactly one")
    return names[0]


def crank_params(system):
    """The CrankTrainParams the run used (defaults + the scenario's parameters)."""
    from cosimshaft.physics import modal
    return modal.spec_from_system(system)[0].crank


def resonance_count(system, band: float = 0.10, orders: int = 10, n_modes: int = 10) -> dict:
    """Campbell resonance points of the system's case (the paper's Fig. 17 count).

    The modal case follows the scenario (:func:`modal.default_case`: rigid/CPC/SBC/MC),
    the running speed is the motor's ``rpm_set``; the first ``n_modes`` undamped modes of
    the linearised train (:func:`body_modal.builder_for`: the spinning FE body for
    ``shaft_model`` fe, else the beam FE train) are crossed with the order lines
    1…``orders``; a torsional crossing within ±``band`` of the running speed is one point (as
    ``cosimshaft campbell``). Returns ``{"count", "case", "rpm", "modes", "crossings"}``."""
    from cosimshaft.physics import body_modal, modal
    from . import campbell as cp

    spec, rpm = modal.spec_from_system(system)
    case = modal.default_case(system)
    tr = body_modal.builder_for(spec).train(case, rpm)
    und = modal.undamped_modes(tr, n_modes)
    modes = [(m.f_hz, m.label) for m in und]
    rep = cp.report(modes, rpm, band, orders)
    cross = [r for r in rep["resonances"] if r["in_band"] and cp.is_torsional(r["label"])]
    return {"count": int(rep["resonance_points"]), "case": case, "rpm": rpm,
            "modes": [{"f_hz": f, "label": lab} for f, lab in modes], "crossings": cross}


def case_details(result, system, n_rev: int = 10, samples_per_rev: int = 256,
                 with_resonance: bool = True, analysis_start: float | None = None) -> dict:
    """Every metric of the run with its breakdown. ``"metrics"`` is :func:`case_metrics`'
    dict; ``"reasons"`` says why a metric is 0 (e.g. no journals); further keys:
    ``"section"`` (:func:`torsion.section_analysis`), ``"piston"``, ``"journal"``,
    ``"stress"``, ``"resonance"``, ``"harmonics_T_crank"`` (orders 1…10, N·m),
    ``"window"`` (:meth:`window.Window.as_dict`: start, end, revolutions, settled start,
    criterion) and ``"warnings"`` (the window's, as in summary.json: it overlaps the
    start-up, was shortened, or holds too few revolutions for ζ of a clearance train).

    The window (:func:`window.analysis_window`): the last ``n_rev`` whole revolutions,
    never before the run settled (not settled: the last 5); with ``analysis_start`` [s] all whole revolutions from
    it (:class:`window.WindowError` when that leaves none)."""
    pre = crank_name(system)
    reasons: dict[str, str] = {}
    for v in ("T_motor_end", "T_crank_end", "theta_1", "omegaj_1"):
        if f"{pre}.{v}" not in result:
            raise CaseError(f"run of {system.name!r}: {pre}.{v} not recorded (needed for the steady "
                            "window and the coupling torques)")
    # torsion's default names are "crank.*"; give it this system's prefix
    view = _Prefixed(result, pre)
    win = window.analysis_window(view, "crank", n_rev, analysis_start, samples_per_rev,
                                 clearance=window.has_clearance(system))
    sec = torsion.section_analysis(view, n_rev, samples_per_rev, window=win)
    mask = sec["mask"]
    pst = piston.piston_errors(result, mask, pre)
    if not pst["throws"]:
        reasons["max_x_err"] = reasons["max_v_err"] = reasons["max_a_err"] = \
            f"no piston errors ({pre}.x_err_i) recorded"
    cp_ = crank_params(system)
    clear = {j: float(c) for j, c in enumerate(cp_.c_bearing, 1)}
    jr = journal.journal_analysis(result, clear, mask, pre)
    if jr["reason"]:
        reasons["max_rub"] = jr["reason"]
    st = stress.stress_analysis(result, cp_, mask, pre)
    if st["reason"]:
        reasons["peak_stress"] = st["reason"]
    res = None
    if with_resonance:
        try:
            res = resonance_count(system)
        except Exception as exc:     # a modal failure must not lose the run's other metrics
            reasons["resonance_count"] = f"modal analysis failed: {exc}"
    else:
        reasons["resonance_count"] = "not computed (with_resonance=False)"
    n = sec["n_rev"]
    harm = metrics.harmonics(result.time, result[f"{pre}.T_crank_end"], sec["f0"], n, 10, samples_per_rev,
                             t_u=sec["t_u"])
    m = {
        "peak_T_motor_end": float(np.max(np.abs(sec["T_motor"]))),
        "peak_T_crank_end": float(np.max(np.abs(sec["T_crank"]))),
        "lag_rate": float(sec["lag_rate"]),
        "lag_rate_rev2": _start_up_lag_rate(view, reasons),
        "zeta": float(sec["zeta"]),
        "angular_amplitude": float(sec["angular_amplitude"]),
        "max_x_err": float(pst["max_x_err"]),
        "max_v_err": float(pst["max_v_err"]),
        "max_a_err": float(pst["max_a_err"]),
        "max_rub": float(jr["max_rub"]),
        "peak_stress": float(st["peak_stress"]),
        "resonance_count": float(res["count"]) if res else 0.0,
    }
    bad = [k for k, v in m.items() if not math.isfinite(v)]
    if bad:
        raise CaseError(f"run of {system.name!r}: non-finite metric(s) {', '.join(bad)}")
    return {"metrics": m, "reasons": reasons, "section": sec, "piston": pst, "journal": jr,
            "stress": st, "resonance": res, "harmonics_T_crank": harm, "prefix": pre,
            "window": win.as_dict(), "warnings": list(win.warnings)}


def case_metrics(result, system, n_rev: int = 10, analysis_start: float | None = None) -> dict[str, float]:
    """The paper's figures of merit of one run, all floats in SI units.

    Every time-domain metric is taken over the analysis window of
    :func:`window.analysis_window`: the last ``n_rev`` whole revolutions (fewer if the run
    is short: all whole revolutions but the first), but never starting before the run
    settled (:func:`window.settle`; a run that has not settled: its last 5 revolutions);
    f0 from the mean crankshaft speed. The window's
    warnings are in :func:`case_details`' ``"warnings"``.

    Parameters
    ----------
    result : Result
        The :class:`~cosimshaft.cosim.results.Result` of ``Master(system, …).run()``
        (or ``Result.from_csv`` of its CSV).
    system : System
        The System that was run (its CrankTrain component gives the output prefix,
        normally ``crank``, and the parameters).
    n_rev : int
        Revolutions of the steady window.
    analysis_start : float, optional
        Start of the window [s]: then all whole revolutions from it to the end.

    Returns
    -------
    dict of str to float
        Keys (see :data:`METRIC_UNITS`):

        * ``peak_T_motor_end``, ``peak_T_crank_end`` [N·m]: max |T| at the coupling's motor
          and crankshaft ends;
        * ``lag_rate`` [-]: share of the area of T_motor_end − T_crank_end above zero (§3.2.2);
        * ``lag_rate_rev2`` [-]: the same over the record's second revolution from its start,
          the paper's "second period" (a start-up figure);
        * ``zeta`` [-]: (ω_max − ω_min)/ω_mean of the crankshaft speed (eq. 13);
        * ``angular_amplitude`` [rad]: half peak-to-peak of the torsional vibration angle of
          throw 1 (crank angle minus its mean-speed rotation);
        * ``max_x_err`` [m], ``max_v_err`` [m/s], ``max_a_err`` [m/s²]: largest |piston
          error| against the ideal joint over all throws (0 for ideal pins);
        * ``max_rub`` [m]: largest rub depth (eccentricity beyond the bearing clearance) over
          the main journals (0 for rigid journals);
        * ``peak_stress`` [Pa]: largest equivalent stress estimate over the journal and pin
          fillets (:mod:`cosimshaft.analysis.stress`: section forces × stated K factors);
        * ``resonance_count`` [-]: torsional Campbell crossings inside ±10 % of the running
          speed for the scenario's modal case (:func:`resonance_count`, ≈1 s of modal analysis;
          0 if the modal analysis fails).

        A metric whose outputs were not recorded is 0 (:func:`case_details` says why).

    Raises
    ------
    CaseError
        A run without the coupling torques, throw-1 angle or journal-1 speed (naming
        the variable), a system without exactly one CrankTrain component, or a metric
        that is not finite.
    WindowError
        ``analysis_start`` leaves no whole revolution of the record.
    """
    return case_details(result, system, n_rev, analysis_start=analysis_start)["metrics"]


def _start_up_lag_rate(view, reasons: dict) -> float:
    """The paper's lag-rate window (revolution 2 from the start), 0 with a reason when the
    record is shorter."""
    try:
        return float(torsion.start_up_lag_rate(view))
    except ValueError as exc:
        reasons["lag_rate_rev2"] = str(exc)
        return 0.0


class _Prefixed:
    """Read-only view of a Result that maps ``crank.X`` to ``<prefix>.X``."""

    def __init__(self, result, prefix: str):
        self._r, self._p = result, prefix

    def _name(self, name: str) -> str:
        return self._p + name[len("crank"):] if name.startswith("crank.") else name

    @property
    def time(self):
        return self._r.time

    def __getitem__(self, name):
        return self._r[self._name(name)]

    def __contains__(self, name):
        return self._name(name) in self._r

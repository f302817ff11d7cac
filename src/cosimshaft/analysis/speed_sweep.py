"""Forced response over the speed range: the steady-state crank-end torque of the
linearised train at each speed (:func:`cosimshaft.physics.crank_train.periodic.periodic_response`:
Hill's method on the stepper's own Jacobian along the rigid rotation, the reciprocating
masses' variable inertia kept), driven by the scenario's indicator-cycle gas forces and
the inertia of the throws, per order and in total, with the torsional resonances and the
API 618 band.

What is linearised: the scenario's train with ideal crosshead pins (a pin clearance is set
to 0: its joint has no linearisation) and its journals rigid or on their films' linear law
about W_static (the OilFilmBearing linear mode, whatever mode the scenario runs); the motor
holds each speed (prescribed). The gas cycle is quasi-static (the same p(θ) at every speed).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace

import numpy as np


class SweepError(ValueError):
    """A scenario the sweep cannot linearise, or bad arguments."""


@dataclass
class SpeedSweep:
    """The result of :func:`speed_sweep`.

    Attributes
    ----------
    rpm : ndarray
        Speeds [rpm].
    orders : ndarray, shape (len(rpm), max_order)
        Crank-end torque amplitude of orders 1…max_order [N·m].
    total : ndarray
        Peak dynamic crank-end torque over a revolution, max |T − T_mean| [N·m].
    mean : ndarray
        Mean crank-end torque [N·m].
    rated_rpm : float
        The scenario's running speed [rpm] (the API 618 band's centre).
    modes_hz : list of float
        Torsional natural frequencies of the train at the rated speed [Hz].
    notes : list of str
        What the linearisation changed from the scenario.
    """
    rpm: np.ndarray
    orders: np.ndarray
    total: np.ndarray
    mean: np.ndarray
    rated_rpm: float
    modes_hz: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def crossings(self, band: float = 0.10) -> list[dict]:
        """Speeds where an order meets a torsional mode (N = 60 f/k) inside the swept range:
        ``{"mode_hz", "order", "rpm", "in_band"}`` (in_band: within ±band of rated)."""
        out = []
        for f in self.modes_hz:
            for k in range(1, self.orders.shape[1] + 1):
                n = 60.0 * f / k
                if self.rpm[0] <= n <= self.rpm[-1]:
                    out.append({"mode_hz": f, "order": k, "rpm": n,
                                "in_band": abs(n - self.rated_rpm) <= band * self.rated_rpm})
        return out

    @property
    def fillet_factor(self) -> float:
        """Shear stress per crank-end torque [Pa/(N·m)] at the coupling-side main-journal
        fillet, K_t·16/(πd³) (:func:`.stress.shaft_stresses` of a unit torque at the default
        journal diameter): the crank-end torque is the torque through that section."""
        from .stress import FilletGeometry, shaft_stresses
        return float(shaft_stresses(1.0, 0.0, FilletGeometry.default().d_journal)[0])

    @property
    def fillet_orders(self) -> np.ndarray:
        """Torsional shear stress amplitude per order [Pa] at that fillet."""
        return self.fillet_factor * self.orders

    @property
    def fillet_total(self) -> np.ndarray:
        """Its dynamic peak over a revolution [Pa]."""
        return self.fillet_factor * self.total

    def to_csv(self, path) -> None:
        """rpm, mean, total and each order's amplitude, then the fillet's shear stress
        (dynamic peak and per order, MPa), one row per speed."""
        k = self.orders.shape[1]
        head = ("rpm,T_mean [N.m],T_dynamic_peak [N.m]," + ",".join(f"T_{i}x [N.m]" for i in range(1, k + 1))
                + ",tau_fillet_peak [MPa]," + ",".join(f"tau_fillet_{i}x [MPa]" for i in range(1, k + 1)))
        rows = np.column_stack([self.rpm, self.mean, self.total, self.orders, self.fillet_total / 1e6,
                                self.fillet_orders / 1e6])
        np.savetxt(path, rows, delimiter=",", header=head, comments="", fmt="%.6g")


def _cylinders(system):
    """The GasForce component's indicator cycle (one cylinder per throw)."""
    from cosimshaft.physics import gas_force as gf

    gas = [c for c in system.components.values() if c.fmu == "GasForce"]
    if len(gas) != 1:
        raise SweepError(f"scenario has {len(gas)} GasForce components; the sweep needs exactly one")
    par = gas[0].parameters
    mode = str(par.get("mode", "indicator"))
    if mode != "indicator":
        raise SweepError(f"GasForce mode = {mode!r}: the sweep takes the indicator cycle (mode = indicator)")
    d = gf.CylinderGas()
    names = [f.name for f in gf.fields(gf.CylinderGas)]
    cyls = []
    for i in range(1, 5):
        kw = {n: float(par.get(f"{n}_{i}", par.get(n, getattr(d, n)))) for n in names}
        cyls.append(gf.CylinderGas(**kw))
    return gf.IndicatorCycle(cyls)


def _linear_train(system):
    """(crank parameters with ideal pins, film inputs or None, notes, rated rpm, the
    modal TrainSpec of the scenario)."""
    from cosimshaft.physics import modal
    from cosimshaft.physics.bearing_short import FILM_DEFAULTS
    from cosimshaft.physics.crank_train import periodic

    try:
        spec, rpm = modal.spec_from_system(system)
    except modal.ModalError as exc:
        raise SweepError(str(exc)) from None
    p, notes = spec.crank, []
    if any(c > 0 for c in p.clearance):
        p = replace(p, clearance=(0.0,) * len(p.clearance))
        notes.append("pin clearance set to 0 (ideal pins: the clearance joint has no linearisation)")
    base_u = None
    # the lumped journals feed nothing back to the torsion (the linearisation drops their
    # states), so only the FE body needs its films' law
    if p.journal_support == "film" and p.shaft_model == "fe":
        films = [c.parameters for c in system.components.values() if c.fmu == "OilFilmBearing"]
        if any(str(b.get("mode", "linear")) != "linear" for b in films):
            notes.append("films linearised about W_static (the OilFilmBearing linear mode)")
        bearings = [{**FILM_DEFAULTS, **{k: float(v) for k, v in b.items() if k in FILM_DEFAULTS}} for b in films]
        try:
            base_u = periodic.linear_film_inputs(bearings, rpm * math.pi / 30.0)
        except ValueError as exc:
            raise SweepError(str(exc)) from None
    return p, base_u, notes, rpm, spec


def _torsional_modes(p, rpm, spec) -> list:
    """Torsional natural frequencies at the rated speed [Hz] (:func:`campbell.torsional_frequencies`
    of the train with ideal pins; the fe body on its films or rigid journals)."""
    from .campbell import torsional_frequencies

    case = "SBC" if p.journal_support == "film" else "rigid"
    return [float(f) for f in torsional_frequencies(replace(spec, crank=p, motor_inertia=None), rpm, case) if f > 0.5]


def speed_sweep(system, rpms, max_order: int = 12, n_harmonics: int = 14, progress=None) -> SpeedSweep:
    """The linearised train's steady crank-end torque at each speed (module doc).

    Parameters
    ----------
    system : System
        The scenario (one CrankTrain, one GasForce in indicator mode).
    rpms : sequence of float
        Speeds [rpm], ascending, > 0.
    max_order : int
        Orders reported (≤ n_harmonics).
    n_harmonics : int
        Harmonics of the Hill solve.
    progress : callable, optional
        Called with each speed done.

    Returns
    -------
    SpeedSweep

    Raises
    ------
    SweepError
        A scenario it cannot linearise, or bad speeds/orders.
    """
    from cosimshaft.physics.crank_train import periodic

    rpms = np.asarray(rpms, float)
    if rpms.ndim != 1 or len(rpms) == 0 or not np.all(np.isfinite(rpms)) or np.any(rpms <= 0):
        raise SweepError("speeds must be finite and > 0")
    if np.any(np.diff(rpms) <= 0):
        raise SweepError("speeds must ascend")
    if not 1 <= max_order <= n_harmonics:
        raise SweepError(f"orders {max_order}: between 1 and {n_harmonics}")
    p, base_u, notes, rated, spec = _linear_train(system)
    # the gas cycle is the same at every speed: each crank angle evaluated once
    gas = functools.lru_cache(maxsize=None)(periodic.indicator_gas_force(p, _cylinders(system)))
    orders, total, mean = [], [], []
    theta = np.linspace(0.0, 2 * np.pi, 256, endpoint=False)
    k = np.arange(1, n_harmonics + 1)
    for r in rpms:
        pr = replace(p, omega0=r * math.pi / 30.0)
        T = periodic.crank_end_torque_orders(pr, periodic.periodic_response(pr, gas, base_u, n_harmonics))
        wave = np.real(np.exp(1j * np.outer(theta, k)) @ T[1:])
        orders.append(np.abs(T[1:max_order + 1]))
        total.append(float(np.max(np.abs(wave))))
        mean.append(float(np.real(T[0])))
        if progress:
            progress(r)
    return SpeedSweep(rpms, np.array(orders), np.array(total), np.array(mean), rated, _torsional_modes(p, rated, spec), notes)


def plot_sweep(sw: SpeedSweep, path, title: str = "Forced response over the speed range", band: float = 0.10):
    """Crank-end torque per order and the dynamic peak against speed (the right axis: the
    coupling-side journal fillet's torsional shear stress), the API 618 band (±band of
    rated) shaded, the torsional resonance speeds marked; writes ``path``."""
    from .figures import pyplot, save

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.2))
    ax.axvspan(sw.rated_rpm * (1 - band), sw.rated_rpm * (1 + band), color="#e8eef8",
               label=f"±{band:.0%} of {sw.rated_rpm:g} rpm (API 618)")
    for kk in range(sw.orders.shape[1]):
        ax.plot(sw.rpm, sw.orders[:, kk], lw=1.1, label=f"{kk + 1}×" if kk < 10 else None)
    ax.plot(sw.rpm, sw.total, "k", lw=2.0, label="dynamic peak")
    for c in sw.crossings(band):
        ax.axvline(c["rpm"], color="#b04040" if c["in_band"] else "#999999", ls=":", lw=1.0)
        ax.annotate(f"{c['mode_hz']:.0f} Hz / {c['order']}×", (c["rpm"], ax.get_ylim()[1]), rotation=90,
                    va="top", ha="right", fontsize=7, color="#7a2f2f" if c["in_band"] else "#666666")
    ax.set_xlabel("speed [rpm]")
    ax.set_ylabel("crank-end torque amplitude [N·m]")
    k = sw.fillet_factor / 1e6
    ax.secondary_yaxis("right", functions=(lambda T: T * k, lambda tau: tau / k)).set_ylabel(
        "coupling-side journal fillet: torsional shear [MPa]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3, loc="best")
    fig.tight_layout()
    return save(fig, path)

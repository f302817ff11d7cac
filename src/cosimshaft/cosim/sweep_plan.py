"""The plan of a sweep: its axes, the mapping of each axis value onto FMU parameters, and
the grid of cases, every one checked against the FMUs before any run starts.

Axes and the parameters they set (values as given on the command line):

====== ====== ===================================================================
axis   unit   parameters
====== ====== ===================================================================
cpc    mm     CrankTrain ``clearance_1..4`` (crosshead-pin radial clearance;
              0 is the ideal joint)
sbc    mm     ``c`` of every OilFilmBearing component and CrankTrain
              ``c_bearing_1..4`` (film and rub limit must describe one bearing)
ps     MPa    GasForce ``Ps_1..4`` (suction, absolute)
pd     MPa    GasForce ``Pd_1..4`` (discharge, absolute)
rpm    rpm    MotorDrive ``rpm_set``; CrankTrain ``omega0`` and every bearing's
              ``omega_nominal`` follow (start at the running speed; film K, C
              linearised at it)
c.p    SI     any numeric parameter ``p`` of component ``c`` (``--set c.p=v1,v2``)
====== ====== ===================================================================

The grid is the Cartesian product of the axes. Every name is checked against the
FMUs' modelDescription before any run starts (:func:`plan`); each case is keyed by a
hash of its complete resolved system (scenario, experiment and every parameter) and of
its FMUs' GUIDs, so a case already written under ``cases/`` is reused whichever grid it
came from, and a changed scenario, stop time or rebuilt FMU never reuses a stale result.
"""
from __future__ import annotations

import copy
import difflib
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path
from typing import Any, Callable, Iterable

from .system import ScenarioError, System

#: axes with a physical meaning: name -> (unit of the values given, description)
NAMED_AXES = {
    "cpc": ("mm", "crosshead-pin clearance"),
    "sbc": ("mm", "main-bearing radial clearance"),
    "ps": ("MPa", "suction pressure"),
    "pd": ("MPa", "discharge pressure"),
    "rpm": ("rpm", "running speed"),
}

N_CYL = 4


class SweepError(ScenarioError):
    """A sweep definition is invalid (unknown name, empty grid, bad value); raised
    before any case runs."""


# ---- axes ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One swept quantity: a named axis (``cpc`` …) or a raw parameter ``comp.param``."""
    name: str
    values: tuple[float, ...]
    param_unit: str = ""      # a raw parameter's unit (from its modelDescription, filled by plan)

    @property
    def unit(self) -> str:
        """Unit of the values: the named axis's, else the parameter's ('' if none)."""
        return NAMED_AXES[self.name][0] if self.name in NAMED_AXES else self.param_unit

    @property
    def label(self) -> str:
        """Column label, ``name [unit]`` (just ``name`` without a unit)."""
        return f"{self.name} [{self.unit}]" if self.unit else self.name


def parse_values(text: str, what: str) -> tuple[float, ...]:
    """Parse a comma-separated list of numbers, ``"0.07,0.10,0.13"`` -> (0.07, 0.1, 0.13).

    Parameters
    ----------
    text : str
        The list as given on the command line.
    what : str
        What the list is for (``"--cpc"``), named in the error message.

    Returns
    -------
    tuple of float
        The values in the order given.

    Raises
    ------
    SweepError
        An empty list, a non-numeric or non-finite entry, or a repeated value.
    """
    items = [s.strip() for s in str(text).split(",")]
    if not any(items):
        raise SweepError(f"{what}: empty list of values")
    out = []
    for s in items:
        if not s:
            raise SweepError(f"{what} = {text!r}: empty entry in the list")
        try:
            v = float(s)
        except ValueError:
            raise SweepError(f"{what} = {text!r}: {s!r} is not a number") from None
        if not math.isfinite(v):
            raise SweepError(f"{what} = {text!r}: {s!r} is not finite")
        if v in out:
            raise SweepError(f"{what} = {text!r}: {s!r} appears twice")
        out.append(v)
    return tuple(out)


def parse_set(text: str) -> Axis:
    """Parse one ``--set`` argument, ``"crank.k_coupling=9e5,1.2e6"``.

    Parameters
    ----------
    text : str
        ``component.parameter=v1,v2,...``.

    Returns
    -------
    Axis
        ``Axis("crank.k_coupling", (9e5, 1.2e6))``; the unit is filled in by :func:`plan`.

    Raises
    ------
    SweepError
        No ``=``, a name that is not ``component.parameter``, or bad values.
    """
    if "=" not in text:
        raise SweepError(f"--set {text!r}: expected component.parameter=v1,v2,...")
    name, vals = text.split("=", 1)
    name = name.strip()
    if name.count(".") != 1 or not all(name.split(".")):
        raise SweepError(f"--set {text!r}: {name!r} is not component.parameter")
    return Axis(name, parse_values(vals, f"--set {name}"))


@dataclass
class Case:
    """One grid point: the axis values (in the axes' units), the parameters they set (SI)
    and the key of the resolved system."""
    params: dict[str, float]
    overrides: dict[str, float]
    key: str = ""
    system: dict = field(default_factory=dict, repr=False)


# ---- parameter mapping ---------------------------------------------------------------------
def _model(comp) -> str:
    """FMU model name of a component (``fmu`` is a model name or a path to a .fmu)."""
    return Path(comp.fmu).stem if str(comp.fmu).endswith(".fmu") else str(comp.fmu)


def _components(system: System, model: str) -> list[str]:
    return [n for n, c in system.components.items() if _model(c) == model]


def _one(system: System, model: str, axis: str) -> str:
    names = _components(system, model)
    if len(names) != 1:
        found = "none" if not names else ", ".join(names)
        raise SweepError(f"--{axis}: scenario {system.name!r} needs exactly one {model} component "
                         f"(found {found})")
    return names[0]


def _scaled(value: float, exponent: int) -> float:
    """value · 10**exponent rounded once, in decimal (0.07 mm -> 7e-05 m, not 7.000000000000001e-05)."""
    return float(Decimal(repr(float(value))).scaleb(exponent))


def axis_overrides(axis: str, value: float, system: System) -> dict[str, float]:
    """The SI parameter values one axis value stands for in ``system``.

    Parameters
    ----------
    axis : str
        A named axis (``cpc``, ``sbc``, ``ps``, ``pd``, ``rpm``) or ``component.parameter``.
    value : float
        The axis value in the axis's unit (mm, MPa, rpm; SI for a raw parameter).
    system : System
        The scenario, to find the components the axis acts on.

    Returns
    -------
    dict of str to float
        ``component.parameter`` -> SI value.

    Raises
    ------
    SweepError
        The scenario does not have exactly one component of the model the axis needs.
    """
    if axis == "cpc":
        crank = _one(system, "CrankTrain", axis)
        return {f"{crank}.clearance_{i}": _scaled(value, -3) for i in range(1, N_CYL + 1)}
    if axis == "sbc":
        crank = _one(system, "CrankTrain", axis)
        out = {f"{b}.c": _scaled(value, -3) for b in _components(system, "OilFilmBearing")}
        out.update({f"{crank}.c_bearing_{i}": _scaled(value, -3) for i in range(1, N_CYL + 1)})
        return out
    if axis in ("ps", "pd"):
        gas = _one(system, "GasForce", axis)
        return {f"{gas}.{axis.capitalize()}_{i}": _scaled(value, 6) for i in range(1, N_CYL + 1)}
    if axis == "rpm":
        out = {f"{_one(system, 'MotorDrive', axis)}.rpm_set": value}
        omega = value * math.pi / 30.0
        out.update({f"{c}.omega0": omega for c in _components(system, "CrankTrain")})
        out.update({f"{b}.omega_nominal": omega for b in _components(system, "OilFilmBearing")})
        return out
    return {axis: value}


def _param(system: System, dotted: str, default: Any = None) -> Any:
    comp, par = dotted.split(".", 1)
    return system.components[comp].parameters.get(par, default)


# ---- checks --------------------------------------------------------------------------------
def _check_axis_meaning(axis: Axis, system: System, start: Callable[[str], Any]) -> None:
    """Reject axes that would set parameters the scenario does not use."""
    v = axis.values
    if axis.name == "cpc" and min(v) < 0:
        raise SweepError(f"--cpc: {min(v)!r} mm; a clearance must be >= 0 (0: ideal joint)")
    if axis.name == "sbc":
        if min(v) <= 0:
            raise SweepError(f"--sbc: {min(v)!r} mm; a bearing clearance must be > 0")
        crank = _one(system, "CrankTrain", "sbc")
        support = _param(system, f"{crank}.journal_support", start(f"{crank}.journal_support"))
        if support != "film" or not _components(system, "OilFilmBearing"):
            raise SweepError(f"--sbc: scenario {system.name!r} has rigid main journals "
                             f"({crank}.journal_support = {support!r}, "
                             f"{len(_components(system, 'OilFilmBearing'))} OilFilmBearing components); "
                             "sweep SBC on a film scenario (sbc, mc)")
    if axis.name in ("ps", "pd"):
        if min(v) <= 0:
            raise SweepError(f"--{axis.name}: {min(v)!r} MPa; an absolute pressure must be > 0")
        gas = _one(system, "GasForce", axis.name)
        mode = _param(system, f"{gas}.mode", start(f"{gas}.mode"))
        if mode != "indicator":
            raise SweepError(f"--{axis.name}: {gas}.mode = {mode!r}; suction and discharge pressures "
                             "act only in mode 'indicator'")
    if axis.name == "rpm":
        if min(v) <= 0:
            raise SweepError(f"--rpm: {min(v)!r}; the speed must be > 0")
        motor = _one(system, "MotorDrive", "rpm")
        mode = _param(system, f"{motor}.mode", start(f"{motor}.mode"))
        if mode not in ("prescribed", "vfd"):
            raise SweepError(f"--rpm: {motor}.mode = {mode!r}; rpm_set acts only in modes "
                             "'prescribed' and 'vfd'")


def _check_pressures(system, over, params, start) -> None:
    """Ps < Pd on every cylinder of one case (when the grid sweeps ps or pd)."""
    gases = _components(system, "GasForce")
    if not any(k in params for k in ("ps", "pd")) or len(gases) != 1:
        return
    g = gases[0]
    for i in range(1, N_CYL + 1):
        ps = over.get(f"{g}.Ps_{i}", _param(system, f"{g}.Ps_{i}", start(f"{g}.Ps_{i}")))
        pd = over.get(f"{g}.Pd_{i}", _param(system, f"{g}.Pd_{i}", start(f"{g}.Pd_{i}")))
        if ps is not None and pd is not None and not pd > ps:
            raise SweepError(f"case {params}: cylinder {i} discharge pressure {pd / 1e6:g} MPa is not "
                             f"above its suction pressure {ps / 1e6:g} MPa")


class _Catalogue:
    """Parameters of each component's FMU, read from its modelDescription."""

    def __init__(self, system: System, fmu_dir: Path | None):
        from fmpy import read_model_description

        from .fmu_loading import resolve_fmu
        self.system, self.vars, self.guids = system, {}, {}
        mds = {}
        for name, comp in system.components.items():
            path = resolve_fmu(comp.fmu, fmu_dir).resolve()
            if path not in mds:
                md = read_model_description(str(path))
                mds[path] = ({v.name: v for v in md.modelVariables}, md.guid)
            self.vars[name], self.guids[name] = mds[path]

    def check(self, dotted: str, source: str) -> None:
        comp, _, par = dotted.partition(".")
        if comp not in self.vars:
            raise SweepError(f"{source}: unknown component {comp!r} in {dotted!r}; scenario "
                             f"{self.system.name!r} has: {', '.join(self.vars)}")
        var = self.vars[comp].get(par)
        params = sorted(n for n, v in self.vars[comp].items() if v.causality == "parameter")
        if var is None or var.causality != "parameter":
            near = difflib.get_close_matches(par, params, n=3)
            hint = f"; did you mean {', '.join(near)}?" if near else f"; parameters: {', '.join(params)}"
            raise SweepError(f"{source}: {comp} ({_model(self.system.components[comp])}) has no "
                             f"parameter {par!r}{hint}")
        if var.type not in ("Real", "Integer"):
            raise SweepError(f"{source}: {dotted} is a {var.type} parameter; a sweep sets numbers only")

    def check_values(self, dotted: str, values: Iterable[float], source: str) -> None:
        comp, _, par = dotted.partition(".")
        if self.vars[comp][par].type == "Integer":
            bad = next((v for v in values if v != int(v)), None)
            if bad is not None:
                raise SweepError(f"{source}: {dotted} is an Integer parameter; {bad!r} is not an integer")

    def unit(self, dotted: str) -> str:
        comp, _, par = dotted.partition(".")
        var = self.vars[comp][par]
        return var.unit or (var.declaredType.unit if var.declaredType else "") or ""

    def start(self, dotted: str) -> Any:
        comp, _, par = dotted.partition(".")
        var = self.vars.get(comp, {}).get(par)
        if var is None or var.start is None:
            return None
        return float(var.start) if var.type in ("Real", "Integer") else var.start


# ---- the grid ------------------------------------------------------------------------------
def case_key(system_dict: dict) -> str:
    """Stable key of a resolved case.

    Parameters
    ----------
    system_dict : dict
        The case's resolved system (and anything else the key must follow, e.g. FMU GUIDs).

    Returns
    -------
    str
        SHA-256 of its canonical JSON, first 16 hex digits.
    """
    text = json.dumps(system_dict, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _check_grid(axes: list[Axis]) -> None:
    """At least one axis, none given twice, none empty."""
    if not axes:
        raise SweepError("empty grid: give at least one of --cpc, --sbc, --ps, --pd, --rpm, --set")
    names = [a.name for a in axes]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup:
        raise SweepError(f"axis {dup!r} given twice")
    for a in axes:
        if not a.values:
            raise SweepError(f"{a.name}: empty list of values")


def _with_stop_time(system: System, stop_time: float | None) -> System:
    """A copy of ``system`` (the caller's stays as it was) with ``stop_time`` if given."""
    system = copy.deepcopy(system)
    if stop_time is not None:
        if not (isinstance(stop_time, (int, float)) and stop_time > system.experiment.start_time):
            raise SweepError(f"--stop-time {stop_time!r}: must be > start_time = "
                             f"{system.experiment.start_time!r} s")
        system.experiment.stop_time = float(stop_time)
    system.experiment.validate()
    return system


def _check_axes(axes: list[Axis], system: System, cat: _Catalogue) -> None:
    """Each axis maps to parameters the FMUs have, no two axes set one parameter; a raw
    parameter axis is replaced in ``axes`` by one carrying the parameter's unit."""
    owner: dict[str, str] = {}
    for k, a in enumerate(axes):
        src = f"--set {a.name}" if a.name not in NAMED_AXES else f"--{a.name}"
        if a.name not in NAMED_AXES and "." not in a.name:
            raise SweepError(f"{a.name!r}: unknown axis; named axes: {', '.join(NAMED_AXES)}, "
                             "or component.parameter")
        _check_axis_meaning(a, system, cat.start)
        for dotted in axis_overrides(a.name, a.values[0], system):
            cat.check(dotted, src)
            if dotted in owner:
                raise SweepError(f"{dotted} is set by both {owner[dotted]} and {src}")
            owner[dotted] = src
        if a.name not in NAMED_AXES:
            cat.check_values(a.name, a.values, src)
            axes[k] = Axis(a.name, a.values, cat.unit(a.name))


def _grid(system: System, axes: list[Axis], cat: _Catalogue) -> list[Case]:
    """The Cartesian product of the axes as cases, each resolved and keyed."""
    names = [a.name for a in axes]
    base = system.to_dict()
    cases = []
    for combo in itertools.product(*(a.values for a in axes)):
        params = dict(zip(names, combo))
        over: dict[str, float] = {}
        for n, v in params.items():
            over.update(axis_overrides(n, v, system))
        _check_pressures(system, over, params, cat.start)
        sd = json.loads(json.dumps(base))
        for dotted, v in over.items():
            comp, par = dotted.split(".", 1)
            sd["components"][comp]["parameters"][par] = v
        # the FMUs' GUIDs are part of the key: a rebuilt FMU may hold another model
        cases.append(Case(params, over, case_key({"system": sd, "fmu_guids": cat.guids}), sd))
    return cases


def plan(system: System, axes: list[Axis], fmu_dir: str | Path | None,
         stop_time: float | None = None) -> list[Case]:
    """Every case of the grid, checked before any run: each axis maps to parameters the
    scenario's FMUs have, no two axes set one parameter, Ps < Pd in every case.

    Parameters
    ----------
    system : System
        The scenario; left unchanged (the cases are built on a copy).
    axes : list of Axis
        The swept quantities. A raw parameter axis is replaced in this list by one
        carrying the parameter's unit (from its modelDescription).
    fmu_dir : str or Path or None
        Folder of built FMUs (None: the master's default lookup).
    stop_time : float, optional
        Simulated time per case [s]; the scenario's when None.

    Returns
    -------
    list of Case
        Grid order: the Cartesian product of the axes' values, the last axis fastest.

    Raises
    ------
    SweepError
        Any invalid axis, value, stop time or case, before any run.
    """
    _check_grid(axes)
    system = _with_stop_time(system, stop_time)
    cat = _Catalogue(system, Path(fmu_dir) if fmu_dir else None)
    _check_axes(axes, system, cat)
    return _grid(system, axes, cat)

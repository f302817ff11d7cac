"""The scenario's component parameters as the FMUs read them: scenario values over the
defaults of the physics dataclasses (:class:`CrankTrainParams`, :class:`MotorParams`,
:class:`CylinderGas`) and of the bearing FMU's variables, checked by the same rules."""
from __future__ import annotations

from dataclasses import fields

import numpy as np

from ..cosim.system import ScenarioError
from ..physics import crank_train as ct
from ..physics import gas_force as gf
from ..physics import motor as mo
from .definitions import bearing_model
from .topology import N_CYL


def _unknown(comp: str, params: dict, known) -> None:
    bad = sorted(set(params) - set(known))
    if bad:
        raise ScenarioError(f"{comp} has no parameter {bad[0]!r}; parameters: {', '.join(sorted(known))}")


def crank_params(comp: str, params: dict) -> ct.CrankTrainParams:
    """CrankTrainParams from the FMU parameters (``name`` / ``name_i``) over the defaults."""
    d = ct.CrankTrainParams()
    kw, known = {}, set()
    for f in fields(d):
        v = getattr(d, f.name)
        if isinstance(v, tuple):
            names = [f"{f.name}_{i + 1}" for i in range(len(v))]
            known |= set(names)
            kw[f.name] = tuple(type(v[i])(params.get(n, v[i])) for i, n in enumerate(names))
        else:
            known.add(f.name)
            kw[f.name] = type(v)(params.get(f.name, v))
    _unknown(comp, params, known)
    p = ct.CrankTrainParams(**kw)
    for name, problem in p.check():
        raise ScenarioError(f"{comp}.{name}: {problem}")
    return p


def motor_params(comp: str, params: dict) -> mo.MotorParams:
    """MotorParams from the FMU parameters over the defaults."""
    d = mo.MotorParams()
    _unknown(comp, params, [f.name for f in fields(d)])
    p = mo.MotorParams(**{f.name: type(getattr(d, f.name))(params.get(f.name, getattr(d, f.name)))
                          for f in fields(d)})
    for name, problem in p.check():
        raise ScenarioError(f"{comp}.{name}: {problem}")
    if p.mode == "induction-dq":
        raise ScenarioError(f"{comp}.mode = 'induction-dq': the monolithic reference has no electrical "
                            "transients (run it co-simulated, without --monolithic)")
    if p.mode == "vfd" and (p.ramp_time > 0 or any(getattr(p, f"A_ripple_{k}") for k in range(1, mo.N_RIPPLE + 1))):
        raise ScenarioError(f"{comp}: the monolithic reference has no vfd ramp or torque ripple (ramp_time, "
                            "A_ripple_k; run it co-simulated, without --monolithic)")
    return p


_GAS_SHARED = ("n_compression", "n_expansion", "loss_suction", "loss_discharge")
_GAS_PER_CYL = ("bore", "d_rod", "Ps", "Pd", "clearance_he", "clearance_ce")


def gas_cylinders(comp: str, params: dict) -> tuple[str, list[gf.CylinderGas], str]:
    """(mode, cylinders, table_file) as the GasForce FMU builds them."""
    d = gf.CylinderGas()
    known = {"mode", "table_file", "stroke", *_GAS_SHARED} | {f"{n}_{i}" for n in _GAS_PER_CYL
                                                              for i in range(1, N_CYL + 1)}
    _unknown(comp, params, known)
    mode = str(params.get("mode", "indicator"))
    if mode not in gf.GAS_MODES:
        raise ScenarioError(f"{comp}.mode = {mode!r}; allowed: {', '.join(gf.GAS_MODES)}")
    cyls = []
    for i in range(1, N_CYL + 1):
        kw = {n: float(params.get(f"{n}_{i}", getattr(d, n))) for n in _GAS_PER_CYL}
        kw.update({n: float(params.get(n, getattr(d, n))) for n in _GAS_SHARED})
        cyl = gf.CylinderGas(stroke=float(params.get("stroke", d.stroke)), **kw)
        for name, problem in cyl.problems(geometry_only=mode == "table"):
            raise ScenarioError(f"{comp}.{name if name in _GAS_SHARED else f'{name}_{i}'}: {problem}")
        cyls.append(cyl)
    return mode, cyls, str(params.get("table_file", ""))


def bearing_parameters(comp: str, params: dict) -> np.ndarray:
    """The bearing FMU's parameter vector P (Reals in order, then String indices)."""
    m = bearing_model()
    var = {v.name: v for v in m.variables if v.causality == "parameter"}
    _unknown(comp, params, var)
    P = []
    for name in m.param_names():
        v = var[name]
        val = params.get(name, v.start)
        if v.is_string:
            if val not in v.choices:
                raise ScenarioError(f"{comp}.{name} = {val!r}; allowed: {', '.join(v.choices)}")
            P.append(float(v.choices.index(val)))
        else:
            P.append(float(val))
    return np.array(P)

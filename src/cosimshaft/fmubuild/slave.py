"""One shared pythonfmu base for every Python FMU of cosimshaft.

Why a base class: pythonfmu 0.7.0 writes neither units, display units, min/max, nor
checks parameters. ``CosimSlave`` adds, once for all FMUs:

* ``parameter`` / ``input`` / ``output`` declarations carrying unit, display unit,
  description, min and max (written into modelDescription.xml, with the matching
  ``UnitDefinitions``); outputs are ``initial="exact"``, parameters have an explicit
  variability (both needed by ``fmpy validate``);
* parameter checking when initialisation ends (``check_parameters``): a failure is
  logged with status fmi2Error naming the parameter, and the instance refuses to step.
  No Python exception is let through to pythonfmu (it reports those as fmi2Fatal and,
  measured, can corrupt the interpreter's reference counts); the status shim shipped
  with each Python FMU returns fmi2Error for any call during which an error was logged;
* a guarded ``do_step``: an exception or a non-finite output is logged with the
  variable name and the time, and the step returns fmi2Discard/fmi2Error instead of
  crashing the host or handing NaN to the master;
* FMU state get/set including internal state (``state_attrs``);
* fast value access: ``fmi2GetReal``/``fmi2SetReal`` resolve each distinct list of value
  references once into a plan (a numpy index into the slave's output/input vector, or a
  list of getters / attribute names) — pythonfmu's own loop looked every variable up and
  type-checked it on every call, which was most of a small FMU's cost per step.
"""
from __future__ import annotations

import math
from typing import Any, Iterable
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String, Boolean
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .units import UNITS


class ParameterError(ValueError):
    """An FMU parameter or input has a value outside its physical range."""


class StepRejected(RuntimeError):
    """The step cannot be completed at this size (e.g. a contact blew up): logged as a
    warning and answered with fmi2Discard, the state left at the step start, so the
    master may retry with a smaller step."""


_KINDS = {float: Real, int: Integer, str: String, bool: Boolean}


class CosimSlave(Fmi2Slave):
    """Base class of every cosimshaft pythonfmu slave (see module docstring).

    Subclasses declare variables in ``__init__`` and implement ``check_parameters``,
    ``setup`` (called once, after the parameters are final) and ``step(t, dt)``.
    """

    author = "cosimshaft"
    license = "MIT"
    version = "0.1.0"
    #: names of attributes (floats or numpy arrays) that hold internal state
    state_attrs: tuple[str, ...] = ()
    #: attribute holding the numpy vector behind ``output(..., index=k)`` outputs
    output_vector = "_y"
    #: attribute holding the numpy vector behind ``input(..., index=k)`` inputs
    input_vector = "_uin"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._meta: dict[str, dict[str, Any]] = {}
        self._fixed: set[int] = set()
        self._initialized = False
        self._failed = ""
        self._outputs: list = []
        self._inputs: list[str] | None = None
        self._get_plans: dict[tuple, tuple] = {}
        self._set_plans: dict[tuple, tuple] = {}
        self._vec_out: dict[int, int] = {}    # value reference -> index in output_vector
        self._vec_in: dict[int, int] = {}     # value reference -> index in input_vector
        self._bad_input = False               # a non-finite value was set since the last step

    # ---- declarations -------------------------------------------------------------
    def _declare(self, name, value, causality, variability, description, unit,
                 display_unit, min, max, initial=None, getter=None, setter=None):
        if unit is not None and unit not in UNITS:
            raise KeyError(f"{type(self).__name__}.{name}: unknown unit {unit!r}")
        if display_unit is not None and display_unit not in UNITS[unit][1]:
            raise KeyError(f"{type(self).__name__}.{name}: {display_unit!r} is no display unit of {unit!r}")
        if getter is None:
            setattr(self, name, value)
        kind = _KINDS[type(value)]
        var = kind(name, causality=causality, variability=variability,
                   description=description, initial=initial, getter=getter, setter=setter)
        self.register_variable(var, nested=False)
        self._meta[name] = {"unit": unit, "displayUnit": display_unit, "min": min, "max": max}
        if variability in (Fmi2Variability.fixed, Fmi2Variability.constant):
            self._fixed.add(var.value_reference)
        return var

    def parameter(self, name: str, value, description: str, unit: str | None = None,
                  display_unit: str | None = None, min=None, max=None, tunable=False):
        """A parameter; ``fixed`` unless ``tunable`` (then changeable between steps)."""
        variability = Fmi2Variability.tunable if tunable else Fmi2Variability.fixed
        return self._declare(name, value, Fmi2Causality.parameter, variability,
                             description, unit, display_unit, min, max)

    def input(self, name: str, value: float, description: str, unit: str | None = None,
              display_unit: str | None = None, min=None, max=None, index: int | None = None):
        """An input; with ``index`` it lives in element ``index`` of the numpy vector
        named by ``input_vector`` (which the subclass creates first) instead of an attribute."""
        getter = setter = None
        if index is not None:
            vec = self.input_vector
            getattr(self, vec)[index] = value
            getter = lambda: float(getattr(self, vec)[index])
            setter = lambda v: getattr(self, vec).__setitem__(index, v)
        var = self._declare(name, float(value), Fmi2Causality.input, Fmi2Variability.continuous,
                            description, unit, display_unit, min, max, getter=getter, setter=setter)
        if index is not None:
            self._vec_in[var.value_reference] = index
        return var

    def output(self, name: str, value: float, description: str, unit: str | None = None,
               display_unit: str | None = None, min=None, max=None, getter=None,
               index: int | None = None):
        """An output; ``getter`` (a callable) reads it from the model instead of an
        attribute; ``index``: element ``index`` of the numpy vector named by ``output_vector``."""
        if index is not None:
            vec = self.output_vector
            getter = lambda: float(getattr(self, vec)[index])
        var = self._declare(name, float(value), Fmi2Causality.output, Fmi2Variability.continuous,
                            description, unit, display_unit, min, max, initial=Fmi2Initial.exact,
                            getter=getter)
        if index is not None:
            self._vec_out[var.value_reference] = index
        self._outputs.append(var)
        return var

    # ---- modelDescription ---------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:
        model_options = dict(model_options)
        model_options.setdefault("canHandleVariableCommunicationStepSize", True)
        model_options.setdefault("canGetAndSetFMUstate", True)
        model_options.setdefault("canSerializeFMUstate", True)
        root = super().to_xml(model_options)
        used = sorted({m["unit"] for m in self._meta.values() if m["unit"]})
        if used:
            ud = Element("UnitDefinitions")
            for uname in used:
                base, disp = UNITS[uname]
                u = SubElement(ud, "Unit", name=uname)
                SubElement(u, "BaseUnit", {k: f"{v:.16g}" for k, v in base.items()})
                for dname, factor in disp.items():
                    SubElement(u, "DisplayUnit", name=dname, factor=f"{factor:.16g}")
            # FMI 2.0 order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
            idx = [i for i, c in enumerate(list(root)) if c.tag == "CoSimulation"][0]
            root.insert(idx + 1, ud)
        # no direct feedthrough: outputs change only in fmi2DoStep (set_real stores inputs)
        for unknown in root.iterfind("ModelStructure/Outputs/Unknown"):
            unknown.set("dependencies", "")
        for sv in root.iter("ScalarVariable"):
            meta = self._meta.get(sv.get("name"))
            typ = sv.find("Real")
            if meta is None or typ is None:
                continue
            for key in ("unit", "displayUnit", "min", "max"):
                val = meta[key]
                if val is not None:
                    typ.set(key, f"{val:.16g}" if isinstance(val, (int, float)) else str(val))
        return root

    # ---- FMI life cycle -----------------------------------------------------------
    def check_parameters(self) -> None:
        """Raise :class:`ParameterError` naming the parameter when a value is invalid."""

    def setup(self) -> None:
        """Prepare internal state once the parameters are final."""

    def step(self, t: float, dt: float) -> None:
        raise NotImplementedError

    def resolve_file(self, name: str):
        """``name`` as given if absolute, else relative to the working directory, else to
        the FMU's resources folder. Raises FileNotFoundError listing where it looked."""
        from pathlib import Path
        import os
        p = Path(name)
        if p.is_absolute():
            if p.is_file():
                return p
            raise FileNotFoundError(f"file {name!r} does not exist")
        tried = [Path(os.getcwd()) / p]
        if self.resources:
            tried.append(Path(self.resources) / p)
        for cand in tried:
            if cand.is_file():
                return cand
        raise FileNotFoundError(f"file {name!r} not found (looked in {', '.join(map(str, tried))})")

    def require(self, ok: bool, name: str, message: str) -> None:
        """Raise a ParameterError naming ``name`` unless ``ok``."""
        if not ok:
            raise ParameterError(f"{type(self).__name__}: parameter {name} = "
                                 f"{getattr(self, name, '?')!r}: {message}")

    def _check_finite_params(self):
        for var in self.vars.values():
            if var.causality in (Fmi2Causality.parameter, Fmi2Causality.input) and isinstance(var, Real):
                v = var.getter()
                if not math.isfinite(v):
                    raise ParameterError(f"{type(self).__name__}: {var.name} = {v!r} is not finite")
                meta = self._meta[var.name]
                if meta["min"] is not None and v < meta["min"]:
                    raise ParameterError(f"{type(self).__name__}: {var.name} = {v!r} is below its minimum {meta['min']:g}")
                if meta["max"] is not None and v > meta["max"]:
                    raise ParameterError(f"{type(self).__name__}: {var.name} = {v!r} is above its maximum {meta['max']:g}")

    def exit_initialization_mode(self):
        try:
            self._check_finite_params()
            self.check_parameters()
            self.setup()
            self._refresh_outputs_checked(0.0)
        except Exception as exc:   # never raise into pythonfmu (see module docstring)
            self._failed = str(exc)
            self.log(str(exc), Fmi2Status.error)
            return
        self._initialized = True
        self._setup_params = self._parameter_values()

    _setup_params: tuple = ()

    def _parameter_values(self) -> tuple:
        """Every parameter's value: what ``setup`` built the model from."""
        return tuple(v.getter() for v in self.vars.values() if v.causality == Fmi2Causality.parameter)

    def outputs_finite(self) -> bool:
        """Fast check that every output is finite; on False the slow path names the
        variable. Exact when every output lives in the output vector."""
        if self._outputs and len(self._vec_out) == len(self._outputs):
            return bool(np.isfinite(getattr(self, self.output_vector)).all())
        return False

    def _refresh_outputs_checked(self, t):
        if self.outputs_finite():
            return
        for var in self._outputs:
            v = var.getter()
            if not math.isfinite(v):
                raise FloatingPointError(
                    f"{type(self).__name__}: output {var.name} = {v!r} at t = {t:.6g} s is not finite")

    # the communication point this instance is at (FMI 2.0: each step starts where the
    # last one ended, or where a restored FMU state was); part of the FMU state
    _time: float = 0.0

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._initialized and math.isfinite(current_time) and \
                abs(current_time - self._time) > 1e-9 * (1.0 + abs(self._time)):
            self.log(f"{type(self).__name__}: fmi2DoStep from t = {current_time:.12g} s but the FMU is at "
                     f"t = {self._time:.12g} s", Fmi2Status.error)
            return False
        ok = self._do_step(current_time, step_size)
        if ok:
            self._time = current_time + step_size
        return ok

    def _do_step(self, current_time: float, step_size: float) -> bool:
        if not self._initialized:
            why = f" failed: {self._failed}" if self._failed else " has not been completed"
            self.log(f"{type(self).__name__}: fmi2DoStep refused, initialisation{why}", Fmi2Status.error)
            return False
        if not (step_size > 0 and math.isfinite(step_size) and math.isfinite(current_time)):
            self.log(f"{type(self).__name__}: fmi2DoStep refused, step from t = {current_time!r} s "
                     f"of size {step_size!r} s: both must be finite, the size positive", Fmi2Status.error)
            return False
        try:
            if self._bad_input:
                self._check_inputs(current_time)
            self.step(current_time, step_size)
            self._refresh_outputs_checked(current_time + step_size)
        except StepRejected as exc:
            self.log(f"{type(self).__name__}: step at t = {current_time:.6g} s discarded: {exc}",
                     Fmi2Status.warning)
            return False
        except Exception as exc:  # report, never crash the host
            self.log(f"{type(self).__name__}: step at t = {current_time:.6g} s failed: {exc}", Fmi2Status.error)
            return False
        return True

    def _check_inputs(self, t):
        """Name the non-finite input (set_real flagged one) and raise."""
        for var in self.vars.values():
            if var.causality == Fmi2Causality.input and isinstance(var, Real):
                v = var.getter()
                if not math.isfinite(v):
                    raise FloatingPointError(
                        f"{type(self).__name__}: input {var.name} = {v!r} at t = {t:.6g} s is not finite")
        self._bad_input = False      # e.g. an overflowing sum of finite values

    # ---- fast value access (see module docstring) -----------------------------------
    def _get_plan(self, key: tuple):
        plan = self._get_plans.get(key)
        if plan is None:
            for vr in key:
                if not isinstance(self.vars[vr], Real):
                    raise TypeError(f"Variable with valueReference={vr} is not of type Real!")
            if key and all(vr in self._vec_out for vr in key):
                plan = (np.array([self._vec_out[vr] for vr in key], dtype=np.intp), None)
            else:
                plan = (None, [self.vars[vr].getter for vr in key])
            self._get_plans[key] = plan
        return plan

    def get_real(self, vrs):
        idx, getters = self._get_plan(tuple(vrs))
        if idx is not None:
            return getattr(self, self.output_vector).take(idx).tolist()
        return [float(g()) for g in getters]

    def _set_plan(self, key: tuple):
        plan = self._set_plans.get(key)
        if plan is None:
            for vr in key:
                if not isinstance(self.vars[vr], Real):
                    raise TypeError(f"Variable with valueReference={vr} is not of type Real!")
            fixed = any(vr in self._fixed for vr in key)
            if key and all(vr in self._vec_in for vr in key):
                plan = (fixed, np.array([self._vec_in[vr] for vr in key], dtype=np.intp), None)
            else:
                plan = (fixed, None, [self.vars[vr].setter for vr in key])
                ro = [self.vars[vr].name for vr, f in zip(key, plan[2]) if f is None]
                if ro:
                    plan = ("read-only", ro, None)
            self._set_plans[key] = plan
        return plan

    def set_real(self, vrs, values):
        key = tuple(vrs)
        fixed, idx, setters = self._set_plan(key)
        if fixed == "read-only":
            self.log(f"{type(self).__name__}: cannot set {', '.join(idx)}: not an input or "
                     "parameter", Fmi2Status.error)
            return
        if fixed and not self._allowed(key):
            return
        s = sum(values)
        if s - s != 0.0:             # NaN or inf among the values: named at the next step
            self._bad_input = True
        if idx is not None:
            getattr(self, self.input_vector)[idx] = values
        else:
            for f, v in zip(setters, values):
                f(v)

    # Reject changes of fixed parameters once initialised (FMI 2.0 §2.2.7): logged as
    # an error (→ fmi2Error through the status shim), the values are not applied.
    def _allowed(self, vrs: Iterable[int]) -> bool:
        if self._initialized:
            bad = [self.vars[vr].name for vr in vrs if vr in self._fixed]
            if bad:
                self.log(f"{type(self).__name__}: cannot set fixed parameter(s) {', '.join(bad)} "
                         "after initialisation", Fmi2Status.error)
                return False
        return True

    def set_integer(self, vrs, values):
        if self._allowed(vrs):
            super().set_integer(vrs, values)

    def set_string(self, vrs, values):
        if self._allowed(vrs):
            super().set_string(vrs, values)

    def set_boolean(self, vrs, values):
        if self._allowed(vrs):
            super().set_boolean(vrs, values)

    # ---- state ----------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        state = super()._get_fmu_state()
        for name in self.state_attrs + ("_initialized", "_time"):
            v = getattr(self, name)
            state[name] = v.tolist() if isinstance(v, np.ndarray) else v
        return state

    def _set_fmu_state(self, state: dict[str, Any]):
        """Restore variables and internal state; a state taken with other parameters
        (FMI 2.0: the state includes them) rebuilds the model from those parameters
        first, so the instance continues exactly like the one the state came from."""
        self._apply_state(state)
        if self._initialized and self._parameter_values() != self._setup_params:
            try:
                self.check_parameters()
                self.setup()
            except Exception as exc:   # never raise into pythonfmu
                self._initialized, self._failed = False, str(exc)
                self.log(f"{type(self).__name__}: restored state: {exc}", Fmi2Status.error)
                return
            self._setup_params = self._parameter_values()
            self._apply_state(state)   # setup() reset what the state holds

    def _apply_state(self, state: dict[str, Any]):
        arrays = {n for n in self.state_attrs if isinstance(getattr(self, n, None), np.ndarray)}
        # fresh arrays each time: the slave may update its arrays in place later
        super()._set_fmu_state({k: (np.array(v, dtype=float) if k in arrays else v) for k, v in state.items()})


def default_experiment(stop_time: float, step_size: float, start_time: float = 0.0) -> DefaultExperiment:
    return DefaultExperiment(start_time=start_time, stop_time=stop_time, step_size=step_size)

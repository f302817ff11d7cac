"""A co-simulation system: components (FMU instances), connections, parameters and
the experiment, built from Python or read from a TOML scenario file.

Scenario file format (all keys shown; units SI)::

    [scenario]
    name = "default"
    description = "…"
    analysis = "steady"     # steady | transient (an event: start-up, fault, load step)
    machine = "paper-4throw"  # a machine file (relative to this file) or a shipped machine:
                            # its components and connections are generated; the sections
                            # below override its parameters and add components/connections
    films = "machine"       # with machine: machine | nonlinear | linear | rigid (all journals)
    load_step = "full"      # with machine: one of its [[load_step]] names (default: all loaded)

    [experiment]
    start_time = 0.0        # s
    stop_time = 1.0         # s
    step_size = 1e-4        # s, communication step
    algorithm = "jacobi"    # jacobi | gauss-seidel | iterative | variable-step | multirate
    extrapolation = 0       # 0 (hold) | 1 (linear, mid-step value)
    record_interval = 1e-4  # s, multiple of step_size

    # iterative, variable-step (see cosim/iterative.py, cosim/variable_step.py)
    sweep = "gauss-seidel"  # jacobi | gauss-seidel: order of the FMU calls in one sweep
    tolerance = 1e-4        # relative (to each coupling signal's running peak), > 0
    abs_tolerance = 1e-9    # absolute floor of the same, > 0
    max_iterations = 10     # iterative: sweeps per macro step, >= 1
    relaxation = 1.0        # iterative: under-relaxation factor in (0, 2)
    aitken = false          # iterative: dynamic Aitken relaxation
    step_min = 1e-7         # s, variable-step bounds (default step_size/1000 and stop - start)
    step_max = 1e-3         # s
    step_control = "error"  # variable-step: error (coupling inputs) | energy (power bonds)

    [components.motor]
    fmu = "MotorDrive"      # model name in the FMU folder, or a path to a .fmu
    step_multiple = 1       # multirate: steps of step_multiple * step_size (integer >= 1)
    [components.motor.parameters]
    mode = "prescribed"

    [[connections]]
    from = "motor.phi"
    to = "crank.phi_motor"
    extrapolation = 0       # optional per-connection override

    [[power_bonds]]         # energy exchanged at an interface (variable-step energy control,
    effort = "crank.T_motor_end"    # exported to SSP for libcosim's ECCO): two outputs of two
    flow = "motor.omega"            # components, each connected to an input of the other
    name = "coupling"               # optional
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosimshaft.machine import MachineError, load_machine, resolve_path

from .machine_system import FILMS, scenario_data

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ALGORITHMS = ("jacobi", "gauss-seidel", "iterative", "variable-step", "multirate")
SWEEPS = ("jacobi", "gauss-seidel")
STEP_CONTROLS = ("error", "energy")
EXTRAPOLATIONS = (0, 1)
#: algorithms that roll FMUs back through fmi2GetFMUstate/fmi2SetFMUstate
ROLLBACK_ALGORITHMS = ("iterative", "variable-step")


class ScenarioError(ValueError):
    """A scenario file or System definition is invalid; the message names file, line and key."""


#: the package's data folder: the embedded scenarios ``<name>.toml`` and records
DATA = Path(__file__).resolve().parent.parent / "data"
#: the scenario run when none is named
DEFAULT_SCENARIO = DATA / "default.toml"

#: most macro steps of one run: beyond, the run (and its record) is refused before
#: anything is allocated (--stop-time 1e12 asked for 1e16 steps and a 3 EiB record)
MAX_MACRO_STEPS = 10**9


@dataclass
class Experiment:
    start_time: float = 0.0
    stop_time: float = 1.0
    step_size: float = 1e-4
    algorithm: str = "jacobi"
    extrapolation: int = 0
    record_interval: float | None = None
    sweep: str = "gauss-seidel"
    tolerance: float = 1e-4
    abs_tolerance: float = 1e-9
    max_iterations: int = 10
    relaxation: float = 1.0
    aitken: bool = False
    step_min: float | None = None
    step_max: float | None = None
    step_control: str = "error"

    @property
    def step_bounds(self) -> tuple[float, float]:
        """(step_min, step_max) with their defaults: step_size/1000 and the run length."""
        lo = self.step_size * 1e-3 if self.step_min is None else self.step_min
        hi = (self.stop_time - self.start_time) if self.step_max is None else self.step_max
        return lo, hi

    def validate(self, where: str = "experiment") -> None:
        if self.algorithm not in ALGORITHMS:
            raise ScenarioError(f"{where}: algorithm = {self.algorithm!r}; allowed: {', '.join(ALGORITHMS)}")
        if self.sweep not in SWEEPS:
            raise ScenarioError(f"{where}: sweep = {self.sweep!r}; allowed: {', '.join(SWEEPS)}")
        if self.step_control not in STEP_CONTROLS:
            raise ScenarioError(f"{where}: step_control = {self.step_control!r}; "
                                f"allowed: {', '.join(STEP_CONTROLS)}")
        for key in ("tolerance", "abs_tolerance"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and v > 0 and v < float("inf")):
                raise ScenarioError(f"{where}: {key} = {v!r}; must be > 0")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) \
                or self.max_iterations < 1:
            raise ScenarioError(f"{where}: max_iterations = {self.max_iterations!r}; must be an integer >= 1")
        if not 0 < self.relaxation < 2:
            raise ScenarioError(f"{where}: relaxation = {self.relaxation!r}; must be in (0, 2)")
        for key in ("step_min", "step_max"):
            v = getattr(self, key)
            if v is not None and not v > 0:
                raise ScenarioError(f"{where}: {key} = {v!r}; must be > 0")
        if self.extrapolation not in EXTRAPOLATIONS:
            raise ScenarioError(f"{where}: extrapolation = {self.extrapolation!r}; allowed: 0, 1")
        for key in ("start_time", "stop_time", "step_size", "record_interval", "step_min", "step_max"):
            v = getattr(self, key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise ScenarioError(f"{where}: {key} = {v!r}; must be a finite number")
        if not self.step_size > 0:
            raise ScenarioError(f"{where}: step_size = {self.step_size!r}; must be > 0")
        if not self.stop_time > self.start_time:
            raise ScenarioError(f"{where}: stop_time = {self.stop_time!r}; must be > start_time = {self.start_time!r}")
        length = self.stop_time - self.start_time
        if self.step_size > length * (1 + 1e-9):
            raise ScenarioError(f"{where}: step_size = {self.step_size!r} s is longer than the run "
                                f"(stop_time - start_time = {length!r} s)")
        steps = length / self.step_size
        if steps > MAX_MACRO_STEPS:
            raise ScenarioError(f"{where}: stop_time = {self.stop_time!r} s at step_size = {self.step_size!r} s "
                                f"asks {steps:.3g} macro steps (at most {MAX_MACRO_STEPS:.0e})")
        if self.algorithm != "variable-step" and abs(steps - round(steps)) > 1e-6 * max(steps, 1.0):
            raise ScenarioError(f"{where}: stop_time - start_time = {length!r} s is not a multiple of "
                                f"step_size = {self.step_size!r} s (the FMUs' stopTime would be passed)")
        if self.record_interval is not None and self.record_interval > length * (1 + 1e-9):
            raise ScenarioError(f"{where}: record_interval = {self.record_interval!r} s is longer than the run "
                                f"({length!r} s): nothing would be recorded after the start")
        if self.record_interval is not None:
            k = self.record_interval / self.step_size
            if not self.record_interval > 0 or abs(k - round(k)) > 1e-9 * k or round(k) < 1:
                raise ScenarioError(f"{where}: record_interval = {self.record_interval!r}; must be a "
                                    f"positive multiple of step_size = {self.step_size!r}")
        lo, hi = self.step_bounds
        if self.step_min is not None and self.step_max is not None and self.step_min > self.step_max:
            raise ScenarioError(f"{where}: step_min = {self.step_min!r}; the step bounds are inverted "
                                f"(step_min > step_max = {self.step_max!r})")
        if self.algorithm == "variable-step" and not lo <= self.step_size <= hi:
            key = "step_min" if self.step_size < lo else "step_max"
            raise ScenarioError(f"{where}: {key} = {getattr(self, key)!r}; the initial step_size = "
                                f"{self.step_size!r} must lie in [step_min, step_max] = [{lo!r}, {hi!r}]")


@dataclass
class Component:
    name: str
    fmu: str
    parameters: dict[str, Any] = field(default_factory=dict)
    where: str = ""           # "file:line" of its definition, for messages
    step_multiple: int = 1    # multirate: this component steps step_multiple * step_size


@dataclass
class PowerBond:
    """An energy port: ``effort`` and ``flow`` are outputs of two different components,
    each connected to an input of the other (torque × speed at a coupling, force ×
    velocity at a pin or journal). The power each side sees is its own output times the
    input it receives; their difference over a step is the energy the coupling creates."""
    effort: str
    flow: str
    name: str = ""
    where: str = ""


@dataclass
class Connection:
    src: str                  # "component.variable" (an output)
    dst: str                  # "component.variable" (an input)
    extrapolation: int | None = None
    where: str = ""

    def split(self) -> tuple[str, str, str, str]:
        sc, sv = self.src.split(".", 1)
        dc, dv = self.dst.split(".", 1)
        return sc, sv, dc, dv


#: what a run's summary reads (``[scenario] analysis``)
ANALYSES = ("steady", "transient")


@dataclass
class System:
    """A co-simulation system: components (FMU instances), connections, power bonds and
    the experiment; built with :meth:`add`, :meth:`connect`, :meth:`bond` or read by
    :meth:`from_toml` / :meth:`from_dict` (the scenario format of the module doc).

    Attributes
    ----------
    name : str
        The system's name (the scenario's, or the file stem).
    description : str
        Free text.
    analysis : str
        ``steady`` (the summary reads the settled revolutions: ζ, orders) or
        ``transient`` (an event: start-up, fault, load step; the summary reads the event:
        peaks and their times, resonance passages, fatigue damage per event).
    components : dict of str to Component
        The FMU instances by component name, in definition order.
    connections : list of Connection
        Output → input connections.
    experiment : Experiment
        Times [s], step size [s], algorithm and its settings.
    source : str or None
        The scenario file it was read from (``"<dict>"`` or the given ``source`` for
        :meth:`from_dict`); None when built in Python.
    power_bonds : list of PowerBond
        The energy ports (variable-step energy control, SSP export).
    fmu_dir : Path or None
        The folder of the system's own FMUs (see below); not compared.
    """
    name: str = "system"
    description: str = ""
    analysis: str = "steady"
    components: dict[str, Component] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    experiment: Experiment = field(default_factory=Experiment)
    source: str | None = None
    power_bonds: list[PowerBond] = field(default_factory=list)
    #: the folder of the system's own FMUs: where :func:`~cosimshaft.cosim.ssp.read_ssp`
    #: unpacked them (``run`` uses it instead of ``--fmus``, ``write_ssp`` falls back to
    #: it); None for a scenario file. Where the FMUs are, not what the system is: not compared.
    fmu_dir: Path | None = field(default=None, compare=False)
    #: the machine the components were generated from (``[scenario] machine``), or None;
    #: its values are in the components' parameters, which are compared
    machine: Any = field(default=None, compare=False)

    # ---- Python API ---------------------------------------------------------------
    def add(self, name: str, fmu: str, **parameters) -> Component:
        """Add a component.

        Parameters
        ----------
        name : str
            Component name: letters, digits and _, not starting with a digit; unique.
        fmu : str
            Model name in the FMU folder, or a path to a ``.fmu``.
        **parameters
            Parameter values by FMU variable name (numbers, booleans, strings), in the
            FMU's units (SI); checked against the FMU when the run instantiates it.

        Returns
        -------
        Component
            The new component (already in :attr:`components`).

        Raises
        ------
        ScenarioError
            ``name`` is taken or not an identifier.
        """
        if name in self.components:
            raise ScenarioError(f"component {name!r} defined twice")
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise ScenarioError(f"component name {name!r}: use letters, digits and _")
        c = Component(name, fmu, dict(parameters))
        self.components[name] = c
        return c

    def connect(self, src: str, dst: str, extrapolation: int | None = None) -> Connection:
        """Connect an output to an input.

        Parameters
        ----------
        src : str
            The output, ``"component.variable"``.
        dst : str
            The input, ``"component.variable"``; each input takes one connection.
        extrapolation : int, optional
            0 (hold) or 1 (linear) for this connection; None: the experiment's.

        Returns
        -------
        Connection
            The new connection (already in :attr:`connections`).

        Raises
        ------
        ScenarioError
            A reference without ``.``, an unknown component, an extrapolation other than
            0 or 1, or ``dst`` already connected. Whether the variables exist is checked
            when the run wires the FMUs.
        """
        c = Connection(src, dst, extrapolation)
        self._check_connection(c)
        self.connections.append(c)
        return c

    def bond(self, effort: str, flow: str, name: str = "") -> PowerBond:
        """Declare a power bond (see :class:`PowerBond`).

        Parameters
        ----------
        effort : str
            The effort output (torque [N·m], force [N]), ``"component.variable"``.
        flow : str
            The flow output (speed [rad/s], velocity [m/s]) of another component.
        name : str
            Bond name, unique; "": ``bond<k>`` with k the bond's 1-based number.

        Returns
        -------
        PowerBond
            The new bond (already in :attr:`power_bonds`).

        Raises
        ------
        ScenarioError
            A bad reference or unknown component, effort and flow of one component,
            either not connected to an input of the other component, or the name taken.
        """
        b = PowerBond(effort, flow, name or f"bond{len(self.power_bonds) + 1}")
        self._check_bond(b)
        self.power_bonds.append(b)
        return b

    def _check_bond(self, b: PowerBond) -> None:
        where = b.where or "power bond"
        for key in ("effort", "flow"):
            ref = getattr(b, key)
            if not isinstance(ref, str) or "." not in ref:
                raise ScenarioError(f"{where}: {key} = {ref!r}; expected 'component.variable'")
            comp = ref.split(".", 1)[0]
            if comp not in self.components:
                raise ScenarioError(f"{where}: {key} = {ref!r}: unknown component {comp!r}; "
                                    f"defined: {', '.join(self.components)}")
        ce, cf = b.effort.split(".", 1)[0], b.flow.split(".", 1)[0]
        if ce == cf:
            raise ScenarioError(f"{where}: flow = {b.flow!r}: effort and flow must be outputs of two "
                                f"different components (both are of {ce!r})")
        for key, ref, other in (("effort", b.effort, cf), ("flow", b.flow, ce)):
            if not any(c.src == ref and c.dst.split(".", 1)[0] == other for c in self.connections):
                raise ScenarioError(f"{where}: {key} = {ref!r} is not connected to an input of {other!r}; "
                                    "a bond needs both directions connected")
        if any(o.name == b.name for o in self.power_bonds if o is not b):
            raise ScenarioError(f"{where}: name = {b.name!r}: power bond defined twice")

    def bond_inputs(self, b: PowerBond) -> tuple[str, str]:
        """The inputs fed by a bond's effort and flow: (effort input, flow input).

        Parameters
        ----------
        b : PowerBond
            A bond whose effort and flow are connected to inputs of each other's
            component (as :meth:`bond` and :meth:`validate` check).

        Returns
        -------
        effort_input, flow_input : str
            ``"component.variable"`` of the input the effort feeds (of the flow's
            component) and of the input the flow feeds (of the effort's component).

        Raises
        ------
        StopIteration
            A side of ``b`` is not connected that way (an unchecked bond).
        """
        ce, cf = b.effort.split(".", 1)[0], b.flow.split(".", 1)[0]
        e_in = next(c.dst for c in self.connections if c.src == b.effort and c.dst.split(".", 1)[0] == cf)
        f_in = next(c.dst for c in self.connections if c.src == b.flow and c.dst.split(".", 1)[0] == ce)
        return e_in, f_in

    def set(self, name: str, value: Any) -> None:
        """Set a parameter by its dotted name ``component.parameter``.

        Parameters
        ----------
        name : str
            ``component.parameter`` (split at the first ``.``).
        value : Any
            The value (in the FMU's units, SI); replaces an earlier one. Checked
            against the FMU when the run instantiates it.

        Raises
        ------
        ScenarioError
            Unknown component.
        ValueError
            ``name`` has no ``.``.
        """
        comp, par = name.split(".", 1)
        if comp not in self.components:
            raise ScenarioError(f"unknown component {comp!r}; defined: {', '.join(self.components)}")
        self.components[comp].parameters[par] = value

    def _check_connection(self, c: Connection) -> None:
        for end, ref in (("from", c.src), ("to", c.dst)):
            if "." not in ref:
                raise ScenarioError(f"{c.where or 'connection'}: {end} = {ref!r}; expected 'component.variable'")
            comp = ref.split(".", 1)[0]
            if comp not in self.components:
                raise ScenarioError(f"{c.where or 'connection'}: {end} = {ref!r}: unknown component {comp!r}; "
                                    f"defined: {', '.join(self.components)}")
        if c.extrapolation is not None and c.extrapolation not in EXTRAPOLATIONS:
            raise ScenarioError(f"{c.where or 'connection'}: extrapolation = {c.extrapolation!r}; allowed: 0, 1")
        if any(o.dst == c.dst for o in self.connections):
            raise ScenarioError(f"{c.where or 'connection'}: input {c.dst} is connected twice")

    def validate(self) -> None:
        """Check the system as a whole: the experiment (:meth:`Experiment.validate`), the
        connections' components, the step multiples (integers >= 1, other than 1 only
        with the multirate algorithm), the power bonds, and that energy step control
        has a power bond.

        Raises
        ------
        ScenarioError
            The first problem found, naming the key (and file:line when known).
        """
        self.experiment.validate()
        for c in self.connections:
            self._check_connection_ends(c)
        for comp in self.components.values():
            m = comp.step_multiple
            where = comp.where or f"components.{comp.name}"
            if isinstance(m, bool) or not isinstance(m, int) or m < 1:
                raise ScenarioError(f"{where}: step_multiple = {m!r} ({comp.name}); must be an integer >= 1")
            if m != 1 and self.experiment.algorithm != "multirate":
                raise ScenarioError(f"{where}: step_multiple = {m!r} ({comp.name}) needs "
                                    f"algorithm = 'multirate' (it is {self.experiment.algorithm!r})")
        for b in self.power_bonds:
            self._check_bond(b)
        if self.experiment.algorithm == "variable-step" and self.experiment.step_control == "energy" \
                and not self.power_bonds:
            raise ScenarioError("experiment: step_control = 'energy' needs at least one [[power_bonds]] entry")

    def _check_connection_ends(self, c):
        for ref in (c.src, c.dst):
            if ref.split(".", 1)[0] not in self.components:
                raise ScenarioError(f"{c.where or 'connection'}: unknown component in {ref!r}")

    # ---- TOML -----------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | Path) -> "System":
        """Read a scenario file (module doc), resolving ``[scenario] extends``: the base
        scenario (a sibling file's stem, a path, or the name of an embedded scenario when
        no sibling file of that name exists) is read and validated first, then its
        experiment keys and component parameters are overridden and its components,
        connections and power bonds extended.

        Parameters
        ----------
        path : str or Path
            The ``.toml`` file (UTF-8), or the name of an embedded scenario (``"default"``,
            ``"mc"``, ``"rigid"`` …: ``DATA/<name>.toml``, see :func:`embedded_scenarios`)
            when no file of that name exists.

        Returns
        -------
        System
            The system, validated, with ``source`` the path.

        Raises
        ------
        ScenarioError
            The file cannot be read, is not UTF-8 or not TOML, an ``extends`` names the
            file itself, a missing file or closes a cycle, or the scenario is invalid;
            the message names file, line and key.
        """
        path = Path(path)
        if not path.is_file() and (embedded := _embedded(str(path))) is not None:
            path = embedded
        text = _read_scenario_text(path)
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: {exc}") from None
        base_ref = data.get("scenario", {}).get("extends") if isinstance(data.get("scenario"), dict) else None
        if base_ref is not None:
            here = path.resolve()
            if here in _EXTENDING:
                chain = " -> ".join(p.name for p in _EXTENDING[_EXTENDING.index(here):] + [here])
                raise ScenarioError(f"{_Locator(str(path), text).at('extends', 'scenario')}: extends = "
                                    f"{base_ref!r} closes a cycle: {chain}")
            _EXTENDING.append(here)
            try:
                data = _extend(path, data, str(base_ref), _Locator(str(path), text))
            finally:
                _EXTENDING.pop()
        return cls.from_dict(data, source=str(path), text=text)

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>", text: str = "") -> "System":
        """Build a system from scenario data (the parsed TOML of the module doc).

        ``[scenario] extends`` is accepted but not resolved here (see :meth:`from_toml`).
        Integer values of float experiment keys are taken as floats.

        Parameters
        ----------
        data : dict
            Sections ``scenario``, ``experiment``, ``components``, ``connections``,
            ``power_bonds``; any other key is refused.
        source : str
            Where the data came from: the ``file`` in messages, the system's
            ``source`` and, without ``[scenario] name``, the name (its stem).
        text : str
            The TOML text of ``data``, used to give messages a line number ("": none).

        Returns
        -------
        System
            The system, validated.

        Raises
        ------
        ScenarioError
            An unknown key or section, a value of the wrong type, no components, a
            component without ``fmu``, a bad connection or power bond, or an invalid
            experiment or system (:meth:`validate`).
        """
        loc = _Locator(source, text)
        _only(data, {"scenario", "experiment", "components", "connections", "power_bonds"}, "", loc)
        sc = data.get("scenario", {})
        _only(sc, {"name", "description", "extends", "analysis", "machine", "films", "load_step"}, "scenario", loc)
        machine = None
        if "machine" in sc:
            machine, data = _with_machine(data, source, loc)
        elif "films" in sc or "load_step" in sc:
            key = "films" if "films" in sc else "load_step"
            raise ScenarioError(f"{loc.at(key, 'scenario')}: {key} needs [scenario] machine")
        analysis = sc.get("analysis", "steady")
        if analysis not in ANALYSES:
            raise ScenarioError(f"{loc.at('analysis', 'scenario')}: analysis = {analysis!r}; allowed: "
                                f"{', '.join(ANALYSES)}")
        sysm = cls(name=str(sc.get("name", Path(source).stem)), description=str(sc.get("description", "")),
                   analysis=analysis, source=source, machine=machine)
        ex = data.get("experiment", {})
        allowed = set(Experiment.__dataclass_fields__)
        _only(ex, allowed, "experiment", loc)
        types = {"algorithm": str, "extrapolation": int, "sweep": str, "step_control": str,
                 "max_iterations": int, "aitken": bool}
        for k, v in ex.items():
            want = types.get(k, float)
            if want is bool:
                if not isinstance(v, bool):
                    raise ScenarioError(f"{loc.at(k, 'experiment')}: {k} = {v!r}; expected true or false")
                continue
            if want is float and isinstance(v, int) and not isinstance(v, bool):
                v = float(v)
            if not isinstance(v, want) or isinstance(v, bool):
                raise ScenarioError(f"{loc.at(k, 'experiment')}: {k} = {v!r}; expected a {want.__name__}")
            ex = {**ex, k: v}
        sysm.experiment = Experiment(**ex)
        try:
            sysm.experiment.validate("experiment")
        except ScenarioError as exc:
            key = str(exc).split(": ", 2)[1].split(" =")[0]
            raise ScenarioError(f"{loc.at(key, 'experiment')}: {str(exc).split(': ', 1)[1]}") from None
        comps = data.get("components", {})
        if not isinstance(comps, dict) or not comps:
            raise ScenarioError(f"{source}: [components] is missing or empty")
        for name, cd in comps.items():
            sec = f"components.{name}"
            _only(cd, {"fmu", "parameters", "step_multiple"}, sec, loc)
            if "fmu" not in cd:
                raise ScenarioError(f"{loc.at(None, sec)}: [{sec}] has no 'fmu' key")
            c = sysm.add(name, str(cd["fmu"]), **cd.get("parameters", {}))
            c.where = loc.at(None, sec)
            if "step_multiple" in cd:
                m = cd["step_multiple"]
                if isinstance(m, bool) or not isinstance(m, int) or m < 1:
                    raise ScenarioError(f"{loc.at('step_multiple', sec)}: step_multiple = {m!r}; "
                                        "must be an integer >= 1")
                c.step_multiple = m
        for i, cd in enumerate(data.get("connections", [])):
            _only(cd, {"from", "to", "extrapolation"}, "connections", loc, index=i)
            if "from" not in cd or "to" not in cd:
                raise ScenarioError(f"{loc.nth_array(i)}: a connection needs 'from' and 'to'")
            conn = Connection(str(cd["from"]), str(cd["to"]), cd.get("extrapolation"), where=loc.nth_array(i))
            _checked_at(lambda: sysm._check_connection(conn), lambda key: loc.nth_array(i, key))
            sysm.connections.append(conn)
        for i, bd in enumerate(data.get("power_bonds", [])):
            _only(bd, {"effort", "flow", "name"}, "power_bonds", loc, index=i, array="power_bonds")
            for key in ("effort", "flow"):
                if key not in bd:
                    raise ScenarioError(f"{loc.nth_array(i, array='power_bonds')}: a power bond needs "
                                        "'effort' and 'flow'")
            b = PowerBond(str(bd["effort"]), str(bd["flow"]), str(bd.get("name", f"bond{i + 1}")),
                          where=loc.nth_array(i, array="power_bonds"))
            _checked_at(lambda: sysm._check_bond(b), lambda key: loc.nth_array(i, key, array="power_bonds"))
            sysm.power_bonds.append(b)
        try:
            sysm.validate()
        except ScenarioError as exc:   # cross-section rules (step multiples, energy control)
            msg = str(exc)
            if msg.startswith("experiment: "):
                key = msg.split(": ", 2)[1].split(" =")[0]
                raise ScenarioError(f"{loc.at(key, 'experiment')}: {msg.split(': ', 1)[1]}") from None
            raise
        return sysm

    def to_dict(self) -> dict:
        """The system as scenario data (:meth:`from_dict` reads it back).

        Returns
        -------
        dict
            ``scenario`` (name, description), ``experiment`` (the keys that are not
            None), ``components`` (``fmu``, ``parameters``, ``step_multiple`` when not 1),
            ``connections`` (``from``, ``to``, ``extrapolation`` when set) and
            ``power_bonds`` when there are any. ``source``, ``fmu_dir`` and the
            file:line locations are not included.
        """
        ex = {k: v for k, v in self.experiment.__dict__.items() if v is not None}
        return {
            "scenario": {"name": self.name, "description": self.description,
                         **({"analysis": self.analysis} if self.analysis != "steady" else {})},
            "experiment": ex,
            "components": {n: {"fmu": c.fmu, "parameters": dict(c.parameters),
                                **({"step_multiple": c.step_multiple} if c.step_multiple != 1 else {})}
                           for n, c in self.components.items()},
            "connections": [{"from": c.src, "to": c.dst, **({"extrapolation": c.extrapolation}
                                                             if c.extrapolation is not None else {})}
                            for c in self.connections],
            **({"power_bonds": [{"effort": b.effort, "flow": b.flow, "name": b.name} for b in self.power_bonds]}
               if self.power_bonds else {}),
        }


#: the scenario files whose ``extends`` chain is being resolved (a cycle check)
_EXTENDING: list[Path] = []


def embedded_scenarios() -> list[str]:
    """The names of the embedded scenarios (``DATA/<name>.toml``), sorted.

    Returns
    -------
    list of str
        ``cpc``, ``default``, ``fe``, ``ideal`` …
    """
    return sorted(p.stem for p in DATA.glob("*.toml"))


def _embedded(ref: str) -> Path | None:
    """``DATA/<name>.toml`` when ``ref`` is a bare name (no folder; ``.toml`` optional) of an
    embedded scenario, else None."""
    p = Path(ref)
    if p.parent != Path(".") or p.suffix not in ("", ".toml"):
        return None
    cand = DATA / f"{p.stem if p.suffix else p.name}.toml"
    return cand if cand.is_file() else None


def _read_scenario_text(path: Path) -> str:
    try:
        return path.read_bytes().decode("utf-8")
    except OSError as exc:
        hint = ""
        if isinstance(exc, FileNotFoundError) and Path(path).parent == Path("."):
            hint = f" (nor an embedded scenario: {', '.join(embedded_scenarios())})"
        raise ScenarioError(f"{path}: cannot read scenario file: {exc.strerror}{hint}") from None
    except UnicodeDecodeError as exc:
        line = exc.object[:exc.start].count(b"\n") + 1
        raise ScenarioError(f"{path}:{line}: not UTF-8 text (byte 0x{exc.object[exc.start]:02x}); "
                            "save the scenario as UTF-8") from None


def _extend(path: Path, data: dict, base_ref: str, loc: "_Locator") -> dict:
    """Merge a scenario onto the one it ``extends`` (a sibling file's stem, a path relative
    to the file, or the name of an embedded scenario when no other sibling file has that
    name): experiment keys and component parameters override, components and connections
    add."""
    base_path = Path(base_ref)
    if not base_path.suffix:
        base_path = path.parent / f"{base_ref}.toml"
    elif not base_path.is_absolute():
        base_path = path.parent / base_path
    embedded = _embedded(base_ref)
    if embedded is not None and embedded.resolve() != path.resolve() and (
            not base_path.exists() or base_path.resolve() == path.resolve()):
        base_path = embedded     # an embedded scenario by name (also from a file of that name)
    if base_path.resolve() == path.resolve():
        raise ScenarioError(f"{loc.at('extends', 'scenario')}: extends = {base_ref!r} names this file itself")
    if not base_path.exists():
        raise ScenarioError(f"{loc.at('extends', 'scenario')}: extends = {base_ref!r}: no file {base_path} "
                            f"and no embedded scenario of that name (embedded: {', '.join(embedded_scenarios())})")
    System.from_toml(base_path)                      # the base must be valid on its own
    base = tomllib.loads(_read_scenario_text(base_path))
    if "extends" in base.get("scenario", {}):
        base = _extend(base_path, base, str(base["scenario"]["extends"]), _Locator(str(base_path), ""))
    merged = _merge(base, data)
    merged["scenario"].pop("extends", None)
    return merged


def _with_machine(data: dict, source: str, loc: "_Locator"):
    """(machine, data merged onto the machine's generated components and connections)
    for a scenario with ``[scenario] machine``."""
    sc = data["scenario"]
    ref = sc["machine"]
    if not isinstance(ref, str):
        raise ScenarioError(f"{loc.at('machine', 'scenario')}: machine = {ref!r}; expected a file name")
    path = resolve_path(ref)
    if not path.exists() and not Path(ref).is_absolute() and Path(source).parent.joinpath(ref).exists():
        path = Path(source).parent / ref
    try:
        machine = load_machine(path)
    except MachineError as exc:
        raise ScenarioError(f"{loc.at('machine', 'scenario')}: machine = {ref!r}: {exc}") from None
    films = sc.get("films", "machine")
    if films not in FILMS:
        raise ScenarioError(f"{loc.at('films', 'scenario')}: films = {films!r}; allowed: {', '.join(FILMS)}")
    try:
        base = scenario_data(machine, films, sc.get("load_step"))
    except ValueError as exc:
        key = "load_step" if "load step" in str(exc) else "machine"
        raise ScenarioError(f"{loc.at(key, 'scenario')}: {exc}") from None
    merged = _merge(base, data)
    for k in ("machine", "films", "load_step"):
        merged["scenario"].pop(k, None)
    return machine, merged


def _merge(base: dict, data: dict) -> dict:
    """Scenario ``data`` onto ``base``: scenario and experiment keys and component
    parameters override, components, connections and power bonds add."""
    merged = {k: v for k, v in base.items()}
    merged["scenario"] = {**base.get("scenario", {}), **data.get("scenario", {})}
    merged["experiment"] = {**base.get("experiment", {}), **data.get("experiment", {})}
    comps = {n: {**c, "parameters": dict(c.get("parameters", {}))}
             for n, c in base.get("components", {}).items()}
    for n, c in data.get("components", {}).items():
        if not isinstance(c, dict):
            continue
        cur = comps.setdefault(n, {"parameters": {}})
        for k, v in c.items():
            if k == "parameters" and isinstance(v, dict):
                cur["parameters"].update(v)
            else:
                cur[k] = v
    merged["components"] = {n: {k: v for k, v in c.items() if v is not None} for n, c in comps.items()}
    merged["connections"] = list(base.get("connections", [])) + list(data.get("connections", []))
    bonds = list(base.get("power_bonds", [])) + list(data.get("power_bonds", []))
    if bonds:
        merged["power_bonds"] = bonds
    return merged


def _checked_at(check, where):
    """Run ``check``; a ScenarioError is re-raised pointing at the offending key's own line
    (``where(key)``: the file:line of that key of this array entry)."""
    try:
        check()
    except ScenarioError as exc:
        msg = str(exc).split(": ", 1)[1]
        key = msg.split(" =")[0] if " =" in msg.split(":")[0] else None
        raise ScenarioError(f"{where(key)}: {msg}") from None


def _only(d: Any, allowed: set, section: str, loc: "_Locator", index: int | None = None,
          array: str = "connections"):
    where = loc.nth_array(index, array=array) if index is not None else None
    if not isinstance(d, dict):
        raise ScenarioError(f"{where or loc.at(None, section)}: [{section}] must be a table")
    for k in d:
        if k not in allowed:
            at = loc.nth_array(index, k, array=array) if index is not None else loc.at(k, section)
            raise ScenarioError(f"{at}: unknown key {k!r} in [{section or 'top level'}]; "
                                f"allowed: {', '.join(sorted(allowed))}")


class _Locator:
    """Finds the line of a key in the TOML text (tomllib keeps no positions)."""

    def __init__(self, source: str, text: str):
        self.source, self.lines = source, text.splitlines()

    def _section_start(self, section: str) -> int:
        if not section:
            return 0
        pat = re.compile(r"^\s*\[\s*" + re.escape(section) + r"\s*\]")
        for i, line in enumerate(self.lines):
            if pat.match(line):
                return i
        return 0

    def at(self, key: str | None, section: str) -> str:
        start = self._section_start(section)
        if key is None:
            return f"{self.source}:{start + 1}" if self.lines else self.source
        pat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
        for i in range(start, len(self.lines)):
            if i > start and self.lines[i].lstrip().startswith("[") and section:
                break
            if pat.match(self.lines[i]):
                return f"{self.source}:{i + 1}"
        return f"{self.source}:{start + 1}" if self.lines else self.source

    def nth_array(self, index: int, key: str | None = None, array: str = "connections") -> str:
        """Line of the index-th [[array]] entry, or of ``key`` inside it."""
        n = -1
        for i, line in enumerate(self.lines):
            if re.match(r"^\s*\[\[\s*" + re.escape(array) + r"\s*\]\]", line):
                n += 1
                if n == index:
                    if key:
                        pat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
                        for j in range(i + 1, len(self.lines)):
                            if self.lines[j].lstrip().startswith("["):
                                break
                            if pat.match(self.lines[j]):
                                return f"{self.source}:{j + 1}"
                    return f"{self.source}:{i + 1}"
        what = "connection" if array == "connections" else array.rstrip("s").replace("_", " ")
        return f"{self.source}: {what} {index + 1}"

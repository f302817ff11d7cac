"""SSP 1.0 export and import of a :class:`~cosimshaft.cosim.system.System`.

An ``.ssp`` archive written by :func:`write_ssp` holds

``SystemStructure.ssd``
    one ``ssd:System`` with an ``ssd:Component`` per FMU instance (its ``ssd:Connectors``
    for every input, output and parameter of the FMU, typed from its modelDescription,
    and one inline ``ssd:ParameterBinding`` with the scenario's parameter values), the
    ``ssd:Connections``, the ``ssd:Units`` used by the connectors and an
    ``ssd:DefaultExperiment`` (start and stop time).
``resources/<Model>.fmu``
    each FMU once, however many instances use it.

The parameter values are bound inline (``ssd:ParameterValues``/``ssv:ParameterSet``), the
form both libcosim (libcosimpy, the ``cosim`` CLI) and Ecos (ecospy, the ``ecos`` CLI) load.
Every component's set has the same name, :data:`PARAMETER_SET` (``initialValues``):
libcosim applies the first set of each component by default, but Ecos applies a parameter
set only when it is named at initialisation (``EcosSimulation.init(parameter_set=…)``, the
``ecos`` CLI option ``--paramSet``), and it merges the sets of all components that share a
name into one.

Both hosts match element names by their literal prefixes (``ssd:``, ``ssc:``, ``ssv:``),
not by namespace, so these prefixes are fixed here and must not be changed.

Annotations (``ssc:Annotation`` inside ``ssd:DefaultExperiment``):

``org.cosimshaft.experiment``
    ``<cs:Experiment stepSize= algorithm= extrapolation= [recordInterval=] [analysis=]/>``:
    the rest of our :class:`~cosimshaft.cosim.system.Experiment` and the system's
    ``analysis`` (when transient), so :func:`read_ssp` round-trips them.
``com.opensimulationplatform``
    ``<osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=…/></osp:Algorithm>``: the step
    size for libcosim when no step size is given to it.

    The iterative/variable-step keys ride along as further attributes (``sweep``,
    ``tolerance``, ``absTolerance``, ``maxIterations``, ``relaxation``, ``aitken``,
    ``stepMin``, ``stepMax``, ``stepControl``; defaults are not written).

A per-connection extrapolation override is an ``org.cosimshaft.connection`` annotation on
the ``ssd:Connection``: ``<cs:Connection extrapolation="1"/>``; a multirate step multiple an
``org.cosimshaft.component`` annotation on the ``ssd:Component``:
``<cs:Component stepMultiple="4"/>``.

Power bonds are an ``org.cosimshaft.powerbonds`` annotation on the ``ssd:System``:
``<cs:PowerBond name= effort="crank.T_motor_end" flow="motor.omega" effortInput=
flowInput=/>`` (the inputs each output feeds, i.e. both half-bonds as libcosim's ECCO
wants them: per side one output and one input). libcosim reads ECCO power bonds only from
its own OspSystemStructure.xml, not from an SSP; ``bench/bench_time_to_accuracy.py``
therefore builds the ECCO execution through libcosimpy from this annotation
(:func:`power_bonds_of`).

:func:`validate_ssd` checks an SSD against the official SSP 1.0 XML schemas of the Modelica
Association (shipped in ``cosimshaft/fmubuild/schema``) plus the structural rules the schema
cannot express (unique names, connections between existing connectors of matching type and
direction, one parameter set per component).
"""
from __future__ import annotations

import atexit
import datetime as _dt
import math
import shutil
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path
from typing import Any

from lxml import etree

from .system import ANALYSES, EXTRAPOLATIONS, Connection, Experiment, PowerBond, ScenarioError, System

NS_SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
NS_SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
NS_SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS_OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
NS_CS = "urn:cosimshaft:ssp-annotations:1"
NSMAP = {"ssd": NS_SSD, "ssc": NS_SSC, "ssv": NS_SSV, "osp": NS_OSP, "cs": NS_CS}

SSD_NAME = "SystemStructure.ssd"
FMU_MIME = "application/x-fmu-sharedlibrary"
PARAMETER_SET = "initialValues"
EXPERIMENT_ANNOTATION = "org.cosimshaft.experiment"
CONNECTION_ANNOTATION = "org.cosimshaft.connection"
COMPONENT_ANNOTATION = "org.cosimshaft.component"
BONDS_ANNOTATION = "org.cosimshaft.powerbonds"
#: Experiment field -> (cs:Experiment attribute, parser) for the keys beyond the fixed step
_EXTRA = {"sweep": ("sweep", str), "tolerance": ("tolerance", float),
          "abs_tolerance": ("absTolerance", float), "max_iterations": ("maxIterations", int),
          "relaxation": ("relaxation", float), "aitken": ("aitken", lambda t: t == "true"),
          "step_min": ("stepMin", float), "step_max": ("stepMax", float),
          "step_control": ("stepControl", str)}
OSP_ANNOTATION = "com.opensimulationplatform"
SCHEMA_DIR = Path(__file__).resolve().parents[1] / "fmubuild" / "schema"

_KINDS = {"input": "input", "output": "output", "parameter": "parameter",
          "calculatedParameter": "calculatedParameter"}
_TYPES = ("Real", "Integer", "Boolean", "String")


class SSPError(ScenarioError):
    """An SSP archive or SSD is invalid or uses something cosimshaft does not support."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NSMAP[prefix]}}}{tag}"


# ---- value formatting -----------------------------------------------------------------------
def _fmt_real(v: float) -> str:
    v = float(v)
    if math.isnan(v):
        return "NaN"
    if math.isinf(v):
        return "INF" if v > 0 else "-INF"
    return repr(v)          # shortest string that reads back to the same double


def _fmt_value(vtype: str, value: Any, where: str) -> str:
    try:
        if vtype == "Real":
            if isinstance(value, bool):
                raise TypeError
            return _fmt_real(value)
        if vtype == "Integer":
            if isinstance(value, bool) or (isinstance(value, float) and not value.is_integer()):
                raise TypeError
            i = int(value)
            if not -2**31 <= i < 2**31:
                raise ValueError
            return str(i)
        if vtype == "Boolean":
            if not isinstance(value, (bool, int)) or value not in (0, 1):
                raise TypeError
            return "true" if value else "false"
        if vtype == "String":
            if not isinstance(value, str):
                raise TypeError
            return value
    except (TypeError, ValueError):
        raise SSPError(f"{where} = {value!r}; expected a {vtype}") from None
    raise SSPError(f"{where}: variables of type {vtype} are not supported in SSP export")


def _parse_value(vtype: str, text: str, where: str) -> Any:
    try:
        if vtype == "Real":
            return float(text)
        if vtype == "Integer":
            return int(text)
        if vtype == "Boolean":
            if text.strip() in ("true", "1"):
                return True
            if text.strip() in ("false", "0"):
                return False
            raise ValueError
        return text
    except ValueError:
        raise SSPError(f"{where}: value {text!r} is not a valid {vtype}") from None


# ---- export ------------------------------------------------------------------------------------
def _resolve_fmus(system: System, fmu_dir) -> tuple[dict[str, str], dict[str, Path]]:
    """component name -> archive file name; archive file name -> FMU path (each FMU once)."""
    from .fmu_loading import resolve_fmu

    comp_file: dict[str, str] = {}
    files: dict[str, Path] = {}
    by_path: dict[Path, str] = {}
    own = system.fmu_dir                        # set by read_ssp: the unpacked FMUs
    for comp in system.components.values():
        try:
            path = resolve_fmu(comp.fmu, Path(fmu_dir) if fmu_dir else None).resolve()
        except ScenarioError:
            if not own:
                raise
            path = resolve_fmu(comp.fmu, Path(own)).resolve()
        if path not in by_path:
            name, n = path.name, 1
            while name in files:          # same file name from two different folders
                n += 1
                name = f"{path.stem}_{n}.fmu"
            by_path[path] = name
            files[name] = path
        comp_file[comp.name] = by_path[path]
    return comp_file, files


def _unit_element(unit) -> etree._Element:
    u = etree.Element(_q("ssc", "Unit"), name=unit.name)
    attrs = {}
    bu = unit.baseUnit
    if bu is not None:
        for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
            e = int(getattr(bu, k, 0) or 0)
            if e:
                attrs[k] = str(e)
        if float(bu.factor) != 1.0:
            attrs["factor"] = _fmt_real(bu.factor)
        if float(bu.offset) != 0.0:
            attrs["offset"] = _fmt_real(bu.offset)
    etree.SubElement(u, _q("ssc", "BaseUnit"), **attrs)
    return u


def _variable_unit(v) -> str | None:
    return v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None) or None


def _ssd_root(system: System) -> etree._Element:
    """The ``ssd:SystemStructureDescription`` element: name, description, generator, date."""
    from cosimshaft import __version__
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=NSMAP)
    root.set("version", "1.0")
    root.set("name", system.name)
    if system.description:
        root.set("description", system.description)
    root.set("generationTool", f"cosimshaft {__version__}")
    root.set("generationDateAndTime",
             _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat().replace("+00:00", "Z"))
    return root


def _add_connectors(cel: etree._Element, md, units_used: dict[str, object]) -> None:
    """``ssd:Connectors`` of a component: every input, output and parameter of its FMU,
    typed from the modelDescription; the units they use go into ``units_used``."""
    unit_defs = {u.name: u for u in (md.unitDefinitions or [])}
    conns = etree.SubElement(cel, _q("ssd", "Connectors"))
    for v in md.modelVariables:
        kind = _KINDS.get(v.causality)
        if kind is None or v.type not in _TYPES:
            # Enumeration/Binary connectors: libcosim aborts on ssc:Enumeration; none of
            # our FMUs has one, and connectors are only required where connected.
            continue
        c = etree.SubElement(conns, _q("ssd", "Connector"), name=v.name, kind=kind)
        if v.description:
            c.set("description", v.description)
        t = etree.SubElement(c, _q("ssc", v.type))
        unit = _variable_unit(v) if v.type == "Real" else None
        if unit:
            t.set("unit", unit)
            if unit in unit_defs:
                units_used.setdefault(unit, unit_defs[unit])
    if not len(conns):
        cel.remove(conns)


def _add_parameter_binding(cel: etree._Element, comp, vars_: dict) -> None:
    """The one inline ``ssd:ParameterBinding`` (set :data:`PARAMETER_SET`) holding the
    component's parameter values; SSPError for a name the FMU has no parameter of."""
    pbs = etree.SubElement(cel, _q("ssd", "ParameterBindings"))
    pb = etree.SubElement(pbs, _q("ssd", "ParameterBinding"))
    pv = etree.SubElement(pb, _q("ssd", "ParameterValues"))
    ps = etree.SubElement(pv, _q("ssv", "ParameterSet"), version="1.0", name=PARAMETER_SET)
    params = etree.SubElement(ps, _q("ssv", "Parameters"))
    for pname, value in comp.parameters.items():
        where = f"{comp.where or comp.name}: {comp.name}.{pname}"
        var = vars_.get(pname)
        if var is None or var.causality not in ("parameter", "input"):
            allowed = sorted(n for n, v in vars_.items() if v.causality == "parameter")
            raise SSPError(f"{comp.where or comp.name}: {comp.name} has no parameter {pname!r}; "
                           f"parameters: {', '.join(allowed)}")
        p = etree.SubElement(params, _q("ssv", "Parameter"), name=pname)
        vt = "Integer" if var.type == "Enumeration" else var.type
        val = etree.SubElement(p, _q("ssv", vt), value=_fmt_value(vt, value, where))
        if vt == "Real" and _variable_unit(var):
            val.set("unit", _variable_unit(var))


def _add_component(elements: etree._Element, comp, fname: str, md,
                   units_used: dict[str, object]) -> dict:
    """The ``ssd:Component`` of one FMU instance (connectors, parameter values, step
    multiple); returns its FMU's variables by name."""
    cel = etree.SubElement(elements, _q("ssd", "Component"), name=comp.name,
                           type=FMU_MIME, source=f"resources/{fname}")
    cel.set("implementation", "CoSimulation")
    vars_ = {v.name: v for v in md.modelVariables}
    _add_connectors(cel, md, units_used)
    if comp.parameters:
        _add_parameter_binding(cel, comp, vars_)
    if comp.step_multiple != 1:
        anns = etree.SubElement(cel, _q("ssd", "Annotations"))
        ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=COMPONENT_ANNOTATION)
        etree.SubElement(ann, _q("cs", "Component"), stepMultiple=str(int(comp.step_multiple)))
    return vars_


def _add_connections(sysel: etree._Element, system: System, variables: dict[str, dict]) -> None:
    """``ssd:Connections``; SSPError for an end that is no output/input of its FMU."""
    cons = etree.SubElement(sysel, _q("ssd", "Connections"))
    for c in system.connections:
        sc, sv, dc, dv = c.split()
        for comp, var, end, want in ((sc, sv, "from", ("output", "parameter", "calculatedParameter")),
                                     (dc, dv, "to", ("input",))):
            v = variables[comp].get(var)
            if v is None or v.causality not in want:
                raise SSPError(f"{c.where or 'connection'}: {end} = {comp}.{var}: "
                               f"no {'/'.join(want)} named {var!r} in {comp}")
        el = etree.SubElement(cons, _q("ssd", "Connection"), startElement=sc, startConnector=sv,
                              endElement=dc, endConnector=dv)
        if c.extrapolation is not None:
            anns = etree.SubElement(el, _q("ssd", "Annotations"))
            ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=CONNECTION_ANNOTATION)
            etree.SubElement(ann, _q("cs", "Connection"), extrapolation=str(int(c.extrapolation)))


def _add_power_bonds(sysel: etree._Element, system: System) -> None:
    """The :data:`BONDS_ANNOTATION` on the ``ssd:System``: both half-bonds of each bond."""
    anns = etree.SubElement(sysel, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=BONDS_ANNOTATION)
    for b in system.power_bonds:
        e_in, f_in = system.bond_inputs(b)
        etree.SubElement(ann, _q("cs", "PowerBond"), name=b.name, effort=b.effort, flow=b.flow,
                         effortInput=e_in, flowInput=f_in)


def _add_default_experiment(root: etree._Element, ex: Experiment, analysis: str = "steady") -> None:
    """``ssd:DefaultExperiment`` with our :data:`EXPERIMENT_ANNOTATION` (the fields beyond
    start and stop time, defaults left out; the system's ``analysis`` when transient) and
    the OSP fixed-step annotation."""
    de = etree.SubElement(root, _q("ssd", "DefaultExperiment"),
                          startTime=_fmt_real(ex.start_time), stopTime=_fmt_real(ex.stop_time))
    anns = etree.SubElement(de, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=EXPERIMENT_ANNOTATION)
    exel = etree.SubElement(ann, _q("cs", "Experiment"), stepSize=_fmt_real(ex.step_size),
                            algorithm=ex.algorithm, extrapolation=str(int(ex.extrapolation)))
    if ex.record_interval is not None:
        exel.set("recordInterval", _fmt_real(ex.record_interval))
    if analysis != "steady":
        exel.set("analysis", analysis)
    default = Experiment()
    for field, (attr, _) in _EXTRA.items():
        v = getattr(ex, field)
        if v is not None and v != getattr(default, field):
            exel.set(attr, ("true" if v else "false") if isinstance(v, bool)
                     else _fmt_real(v) if isinstance(v, float) else str(v))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=OSP_ANNOTATION)
    alg = etree.SubElement(ann, _q("osp", "Algorithm"))
    etree.SubElement(alg, _q("osp", "FixedStepAlgorithm"), baseStepSize=_fmt_real(ex.step_size))


def build_ssd(system: System, fmu_dir=None) -> tuple[etree._ElementTree, dict[str, Path]]:
    """The SSD of ``system`` and the FMUs it references (archive name -> path)."""
    from fmpy import read_model_description

    system.validate()
    comp_file, files = _resolve_fmus(system, fmu_dir)
    mds = {name: read_model_description(str(path)) for name, path in files.items()}

    root = _ssd_root(system)
    sysel = etree.SubElement(root, _q("ssd", "System"), name=system.name)
    if system.description:
        sysel.set("description", system.description)
    elements = etree.SubElement(sysel, _q("ssd", "Elements"))
    units_used: dict[str, object] = {}
    variables: dict[str, dict] = {}
    for comp in system.components.values():
        fname = comp_file[comp.name]
        variables[comp.name] = _add_component(elements, comp, fname, mds[fname], units_used)
    if system.connections:
        _add_connections(sysel, system, variables)
    if system.power_bonds:
        _add_power_bonds(sysel, system)
    if units_used:
        units = etree.SubElement(root, _q("ssd", "Units"))
        for name in sorted(units_used):
            units.append(_unit_element(units_used[name]))
    _add_default_experiment(root, system.experiment, system.analysis)
    return etree.ElementTree(root), files


def write_ssp(system: System, path: str | Path, fmu_dir: str | Path | None = None) -> Path:
    """Write ``system`` as an SSP 1.0 archive at ``path``; returns the path.

    ``fmu_dir`` is where component ``fmu`` names are looked up (as by the master; a system
    read by :func:`read_ssp` falls back to its own ``fmu_dir``). The SSD is validated
    (:func:`validate_ssd`) before the archive is written, which is replaced atomically.
    """
    tree, files = build_ssd(system, fmu_dir)
    xml = etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    validate_ssd(xml)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    with zipfile.ZipFile(tmp, "w") as z:
        info = zipfile.ZipInfo(SSD_NAME, date_time=_dt.datetime.now().timetuple()[:6])
        z.writestr(info, xml, compress_type=zipfile.ZIP_DEFLATED)
        for name, fpath in files.items():
            # an FMU is already a zip: store it
            z.write(fpath, f"resources/{name}", compress_type=zipfile.ZIP_STORED)
    tmp.replace(path)
    return path


# ---- validation ---------------------------------------------------------------------------------
@lru_cache(maxsize=1)
def ssd_schema() -> etree.XMLSchema:
    """The SSP 1.0 SSD schema combined with the SSV schema, so inline ``ssv:ParameterSet``
    contents (which the SSD schema admits laxly) are validated too."""
    for f in ("SystemStructureCommon.xsd", "SystemStructureDescription.xsd", "SystemStructureParameterValues.xsd"):
        if not (SCHEMA_DIR / f).exists():
            raise SSPError(f"SSP schema {f} is missing from {SCHEMA_DIR}")
    wrapper = (
        '<xs:schema xmlns:xs="http://www.w3.org/2001/XMLSchema">'
        f'<xs:import namespace="{NS_SSD}" schemaLocation="SystemStructureDescription.xsd"/>'
        f'<xs:import namespace="{NS_SSV}" schemaLocation="SystemStructureParameterValues.xsd"/>'
        '</xs:schema>')
    doc = etree.fromstring(wrapper.encode(), base_url=(SCHEMA_DIR / "wrapper.xsd").as_uri())
    return etree.XMLSchema(doc)


def _as_tree(ssd) -> etree._ElementTree:
    if isinstance(ssd, etree._ElementTree):
        return ssd
    if isinstance(ssd, etree._Element):
        return etree.ElementTree(ssd)
    try:
        if isinstance(ssd, (bytes, bytearray)):
            return etree.ElementTree(etree.fromstring(bytes(ssd)))
        return etree.parse(str(ssd))
    except etree.XMLSyntaxError as exc:
        raise SSPError(f"SSD is not well-formed XML: {exc}") from None


def ssd_problems(ssd, members: set[str] | None = None, portable: bool = True) -> list[str]:
    """Every schema violation and structural problem of an SSD (empty when valid).

    ``members``: the archive's file names, to check that component sources exist.
    ``portable``: also report what SSP allows but libcosim or Ecos do not load (untyped
    connectors, more than one parameter binding per component).
    """
    tree = _as_tree(ssd)
    schema = ssd_schema()
    problems = [] if schema.validate(tree) else [f"line {e.line}: {e.message}" for e in schema.error_log]
    root = tree.getroot()
    if root.tag != _q("ssd", "SystemStructureDescription"):
        return problems + [f"root element is {root.tag}, not ssd:SystemStructureDescription"]
    problems += _parameter_values_problems(root)
    for sysel in root.iter(_q("ssd", "System")):
        names = _element_problems(sysel, members, portable, problems)
        problems += _connection_problems(sysel, names)
    return problems


def _parameter_values_problems(root: etree._Element) -> list[str]:
    """Inline parameter sets are admitted laxly by the SSD schema: check them strictly."""
    problems = []
    for ps in root.iter(_q("ssd", "ParameterValues")):
        for child in ps:
            if isinstance(child.tag, str) and child.tag != _q("ssv", "ParameterSet"):
                problems.append(f"line {child.sourceline}: ParameterValues holds {child.tag}, not ssv:ParameterSet")
    return problems


def _element_problems(sysel: etree._Element, members: set[str] | None, portable: bool,
                      problems: list[str]) -> dict[str, dict[str, etree._Element]]:
    """Append the problems of the elements of system ``sysel`` to ``problems`` (names,
    connectors, component sources and bindings); returns element name -> connector name
    -> ``ssd:Connector``."""
    names: dict[str, dict[str, etree._Element]] = {}
    elements = sysel.find("ssd:Elements", NSMAP)
    for el in ([] if elements is None else elements):
        if not isinstance(el.tag, str):
            continue
        name = el.get("name")
        if name in names:
            problems.append(f"line {el.sourceline}: element name {name!r} used twice in system {sysel.get('name')!r}")
        names[name] = _connectors_of(el, name, portable, problems)
        if el.tag == _q("ssd", "Component"):
            problems += _component_problems(el, name, members, portable)
    return names


def _connectors_of(el: etree._Element, name: str, portable: bool,
                   problems: list[str]) -> dict[str, etree._Element]:
    """The connectors of element ``el`` by name; their problems appended to ``problems``."""
    conns = {}
    for cn in el.findall("ssd:Connectors/ssd:Connector", NSMAP):
        if cn.get("name") in conns:
            problems.append(f"line {cn.sourceline}: connector {name}.{cn.get('name')} defined twice")
        conns[cn.get("name")] = cn
        if portable and _connector_type(cn) is None:
            problems.append(f"line {cn.sourceline}: connector {name}.{cn.get('name')} has no type "
                            "(libcosim and Ecos need ssc:Real/Integer/Boolean/String)")
    return conns


def _component_problems(el: etree._Element, name: str, members: set[str] | None,
                        portable: bool) -> list[str]:
    """A component whose source is not in the archive or (``portable``) that has more
    than one parameter binding."""
    problems = []
    src = el.get("source", "")
    if members is not None and src not in members:
        problems.append(f"line {el.sourceline}: component {name!r}: source {src!r} is not in the archive")
    sets = el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NSMAP)
    if portable and len(sets) > 1:
        problems.append(f"line {el.sourceline}: component {name!r} has {len(sets)} parameter bindings; "
                        "Ecos keeps only the last one of a given set name")
    return problems


def _connection_problems(sysel: etree._Element, names: dict[str, dict[str, etree._Element]]) -> list[str]:
    """Connections of system ``sysel`` between missing connectors, of the wrong kind or of
    different types, and inputs connected twice."""
    problems = []
    seen_inputs = set()
    for c in sysel.findall("ssd:Connections/ssd:Connection", NSMAP):
        ends = [_connection_end(c, side, want, names, problems)
                for side, want in (("start", ("output", "parameter", "calculatedParameter", "inout")),
                                   ("end", ("input", "inout")))]
        types = [_connector_type(e) for e in ends if e is not None]
        if len(types) == 2 and None not in types and types[0] != types[1]:
            problems.append(f"line {c.sourceline}: {c.get('startElement')}.{c.get('startConnector')} "
                            f"({_connector_type(ends[0])}) and {c.get('endElement')}.{c.get('endConnector')} "
                            f"({_connector_type(ends[1])}) have different types")
        key = (c.get("endElement"), c.get("endConnector"))
        if key in seen_inputs:
            problems.append(f"line {c.sourceline}: input {key[0]}.{key[1]} is connected twice")
        seen_inputs.add(key)
    return problems


def _connection_end(c: etree._Element, side: str, want: tuple[str, ...],
                    names: dict[str, dict[str, etree._Element]], problems: list[str]) -> etree._Element | None:
    """The ``ssd:Connector`` at the ``side`` ("start" or "end") of connection ``c``, None
    when there is none; its problems appended to ``problems`` (a connector of a kind not
    in ``want`` is still returned)."""
    el, cn = c.get(f"{side}Element"), c.get(f"{side}Connector")
    if el is None:
        problems.append(f"line {c.sourceline}: connection to a system connector ({cn!r}) "
                        "is not supported")
        return None
    if el not in names:
        problems.append(f"line {c.sourceline}: connection {side}Element {el!r} does not exist")
        return None
    conn = names[el].get(cn)
    if conn is None:
        problems.append(f"line {c.sourceline}: element {el!r} has no connector {cn!r}")
        return None
    if conn.get("kind") not in want:
        problems.append(f"line {c.sourceline}: {el}.{cn} has kind {conn.get('kind')!r}; "
                        f"a connection {side} needs {' or '.join(want)}")
    return conn


def _connector_type(cn: etree._Element) -> str | None:
    for t in _TYPES + ("Enumeration", "Binary"):
        if cn.find(f"ssc:{t}", NSMAP) is not None:
            return t
    return None


def validate_ssd(ssd, members: set[str] | None = None, portable: bool = True) -> None:
    """Raise :class:`SSPError` listing every problem :func:`ssd_problems` finds."""
    problems = ssd_problems(ssd, members, portable)
    if problems:
        raise SSPError("invalid SSD:\n  " + "\n  ".join(problems))


def validate_ssp(path: str | Path) -> None:
    """Validate the ``SystemStructure.ssd`` of an archive and that its FMU sources exist."""
    path = Path(path)
    with _open_zip(path) as z:
        members = set(z.namelist())
        if SSD_NAME not in members:
            raise SSPError(f"{path}: no {SSD_NAME} in the archive")
        xml = _read_member(z, SSD_NAME, MAX_SSD_BYTES, path)
    try:
        validate_ssd(xml, members)
    except SSPError as exc:
        raise SSPError(f"{path}: {exc}") from None


#: the largest members read from an archive (checked on the declared size before
#: reading: a 2.2 MB archive holding a 400 MB SSD took 858 MB before the parser refused)
MAX_SSD_BYTES = 64 * 2**20
MAX_FMU_BYTES = 2**30


def _read_member(z: zipfile.ZipFile, name: str, limit: int, path: Path) -> bytes:
    size = z.getinfo(name).file_size
    if size > limit:
        raise SSPError(f"{path}: {name} unpacks to {size / 2**20:.1f} MiB, more than the "
                       f"{limit / 2**20:.0f} MiB accepted")
    return z.read(name)


def _open_zip(path: Path) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(path)
    except FileNotFoundError:
        raise SSPError(f"{path}: no such file") from None
    except zipfile.BadZipFile:
        raise SSPError(f"{path}: not an SSP (zip) archive") from None


# ---- import -------------------------------------------------------------------------------------
_TEMP_DIRS: list[str] = []


@atexit.register
def remove_temporary_folders() -> None:
    """Delete the folders imported SSPs were unpacked into (also called by a process that
    leaves with ``os._exit``, which skips atexit)."""
    while _TEMP_DIRS:
        shutil.rmtree(_TEMP_DIRS.pop(), ignore_errors=True)


def read_ssp(path: str | Path, fmu_dir: str | Path | None = None, validate: bool = True) -> System:
    """Read an SSP 1.0 archive (or an unpacked folder, or a bare ``.ssd``) into a System.

    The FMUs are unpacked into ``fmu_dir`` (default: a temporary folder removed at exit),
    which becomes the returned system's :attr:`~System.fmu_dir`; component ``fmu`` fields
    are the FMU file names without ``.fmu`` (a component exported from a path to a .fmu
    comes back as that file's name). Only a flat system of FMU components with inline
    parameter values is supported. ``validate``: check the SSD first (:func:`validate_ssd`).
    """
    path = Path(path)
    if path.is_dir() or path.suffix == ".ssd":
        ssd_path = path / SSD_NAME if path.is_dir() else path
        base = ssd_path.parent
        try:
            xml = ssd_path.read_bytes()
        except OSError as exc:
            raise SSPError(f"{ssd_path}: cannot read: {exc.strerror}") from None
        members = None
        z = None
    else:
        z = _open_zip(path)
        members = set(z.namelist())
        if SSD_NAME not in members:
            raise SSPError(f"{path}: no {SSD_NAME} in the archive")
        xml = _read_member(z, SSD_NAME, MAX_SSD_BYTES, path)
        base = None
    try:
        if validate:
            try:
                validate_ssd(xml, members, portable=False)
            except SSPError as exc:
                raise SSPError(f"{path}: {exc}") from None
        root = etree.fromstring(xml)
        if fmu_dir is None:
            fmu_dir = tempfile.mkdtemp(prefix="cosimshaft_ssp_")
            _TEMP_DIRS.append(fmu_dir)
        fmu_dir = Path(fmu_dir)
        fmu_dir.mkdir(parents=True, exist_ok=True)
        taken: dict[str, str] = {}
        system = _system_from_root(root, path, lambda src: _fetch(src, z, base, fmu_dir, path, taken))
    finally:
        if z is not None:
            z.close()
    system.source = str(path)
    system.fmu_dir = fmu_dir
    return system


def _fetch(src: str, z: zipfile.ZipFile | None, base: Path | None, fmu_dir: Path, path: Path,
           taken: dict[str, str]) -> str:
    """Copy the FMU ``src`` (relative to the SSD) into ``fmu_dir``; return its model name.
    ``taken`` maps the file names used so far to their sources: two sources of one name
    in different folders get different names, not one file overwriting the other."""
    if "://" in src or src.startswith("/") or ".." in Path(src).parts:
        raise SSPError(f"{path}: component source {src!r}: only relative paths inside the SSP are supported")
    name = Path(src).name
    if not name.endswith(".fmu"):
        raise SSPError(f"{path}: component source {src!r} is not an .fmu")
    k = 1
    while taken.setdefault(name, src) != src:
        k += 1
        name = f"{Path(src).stem}_{k}.fmu"
    target = fmu_dir / name
    if z is not None:
        try:
            data = _read_member(z, src, MAX_FMU_BYTES, path)
        except KeyError:
            raise SSPError(f"{path}: component source {src!r} is not in the archive") from None
        if not target.exists() or target.read_bytes() != data:
            target.write_bytes(data)
    else:
        source = base / src
        if not source.exists():
            raise SSPError(f"{path}: component source {src!r} not found next to the SSD")
        if source.resolve() != target.resolve():
            shutil.copyfile(source, target)
    return target.stem


def _system_from_root(root: etree._Element, path: Path, fetch) -> System:
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise SSPError(f"{path}: not an SSD (root element {root.tag})")
    sysel = root.find("ssd:System", NSMAP)
    if sysel is None:
        raise SSPError(f"{path}: the SSD has no ssd:System")
    system = System(name=root.get("name") or sysel.get("name") or path.stem,
                    description=root.get("description") or sysel.get("description") or "")
    fetched: dict[str, str] = {}
    elements = sysel.find("ssd:Elements", NSMAP)
    for el in ([] if elements is None else elements):
        if not isinstance(el.tag, str):
            continue
        where = f"{path}:{el.sourceline}"
        if el.tag != _q("ssd", "Component"):
            raise SSPError(f"{where}: {etree.QName(el).localname} elements (nested systems, signal "
                           "dictionaries) are not supported; only FMU components")
        if el.get("type", FMU_MIME) != FMU_MIME:
            raise SSPError(f"{where}: component {el.get('name')!r} of type {el.get('type')!r}: only FMUs are supported")
        src = el.get("source")
        if src not in fetched:
            fetched[src] = fetch(src)
        try:
            comp = system.add(el.get("name"), fetched[src])
        except ScenarioError as exc:
            raise SSPError(f"{where}: {exc}") from None
        comp.where = where
        for pb in el.findall("ssd:ParameterBindings/ssd:ParameterBinding", NSMAP):
            comp.parameters.update(_binding_values(pb, path))
        for x in el.xpath(f"ssd:Annotations/ssc:Annotation[@type='{COMPONENT_ANNOTATION}']/cs:Component",
                          namespaces=NSMAP):
            try:
                comp.step_multiple = int(x.get("stepMultiple", "1"))
            except ValueError:
                raise SSPError(f"{path}:{x.sourceline}: stepMultiple = {x.get('stepMultiple')!r}; "
                               "expected an integer") from None
    for c in sysel.findall("ssd:Connections/ssd:Connection", NSMAP):
        where = f"{path}:{c.sourceline}"
        if c.find("ssc:LinearTransformation", NSMAP) is not None or len(c.xpath(
                "ssc:BooleanMappingTransformation|ssc:IntegerMappingTransformation|"
                "ssc:EnumerationMappingTransformation", namespaces=NSMAP)):
            raise SSPError(f"{where}: connection transformations are not supported")
        extrap = None
        for x in c.xpath(f"ssd:Annotations/ssc:Annotation[@type='{CONNECTION_ANNOTATION}']/cs:Connection",
                         namespaces=NSMAP):
            extrap = int(x.get("extrapolation"))
        conn = Connection(f"{c.get('startElement')}.{c.get('startConnector')}",
                          f"{c.get('endElement')}.{c.get('endConnector')}", extrap, where=where)
        try:
            system._check_connection(conn)
        except ScenarioError as exc:
            raise SSPError(str(exc)) from None
        system.connections.append(conn)
    for x in sysel.xpath(f"ssd:Annotations/ssc:Annotation[@type='{BONDS_ANNOTATION}']/cs:PowerBond",
                         namespaces=NSMAP):
        b = PowerBond(x.get("effort", ""), x.get("flow", ""), x.get("name", ""), where=f"{path}:{x.sourceline}")
        try:
            system._check_bond(b)
        except ScenarioError as exc:
            raise SSPError(str(exc)) from None
        system.power_bonds.append(b)
    system.experiment = _experiment(root, path)
    system.analysis = _analysis(root)
    try:
        system.validate()
    except ScenarioError as exc:
        raise SSPError(f"{path}: {exc}") from None
    return system


def power_bonds_of(ssd) -> list[dict[str, str]]:
    """The power bonds annotated on an SSD (bytes, path or tree): dicts with name, effort,
    flow, effortInput, flowInput (``component.variable``)."""
    root = _as_tree(ssd).getroot()
    return [dict(x.attrib) for x in root.xpath(
        f"ssd:System/ssd:Annotations/ssc:Annotation[@type='{BONDS_ANNOTATION}']/cs:PowerBond",
        namespaces=NSMAP)]


def _binding_values(pb: etree._Element, path: Path) -> dict[str, Any]:
    if pb.get("source"):
        raise SSPError(f"{path}:{pb.sourceline}: parameter bindings from external .ssv files are not "
                       "supported; bind the values inline")
    if pb.find("ssd:ParameterMapping", NSMAP) is not None:
        raise SSPError(f"{path}:{pb.sourceline}: parameter mappings are not supported")
    prefix = pb.get("prefix", "")
    out: dict[str, Any] = {}
    for p in pb.findall("ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NSMAP):
        name = p.get("name")
        if prefix and name.startswith(prefix):
            name = name[len(prefix):]
        for vt in _TYPES + ("Enumeration",):
            v = p.find(f"ssv:{vt}", NSMAP)
            if v is not None:
                if vt == "Enumeration":
                    raise SSPError(f"{path}:{p.sourceline}: Enumeration parameter {name!r} is not supported")
                out[name] = _parse_value(vt, v.get("value"), f"{path}:{p.sourceline}: parameter {name!r}")
                break
        else:
            raise SSPError(f"{path}:{p.sourceline}: parameter {name!r} has no supported value type")
    return out


def _analysis(root: etree._Element) -> str:
    """The system's ``analysis`` from our experiment annotation (default steady)."""
    got = root.xpath(f"ssd:DefaultExperiment/ssd:Annotations/ssc:Annotation[@type='{EXPERIMENT_ANNOTATION}']"
                     "/cs:Experiment/@analysis", namespaces=NSMAP)
    return str(got[0]) if got and got[0] in ANALYSES else "steady"


def _experiment(root: etree._Element, path: Path) -> Experiment:
    ex = Experiment()
    de = root.find("ssd:DefaultExperiment", NSMAP)
    if de is None:
        return ex
    if de.get("startTime") is not None:
        ex.start_time = float(de.get("startTime"))
    if de.get("stopTime") is not None:
        ex.stop_time = float(de.get("stopTime"))
    osp = de.xpath(f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/osp:Algorithm/"
                   "osp:FixedStepAlgorithm/@baseStepSize", namespaces=NSMAP)
    if osp:
        ex.step_size = float(osp[0])
    ours = de.xpath(f"ssd:Annotations/ssc:Annotation[@type='{EXPERIMENT_ANNOTATION}']/cs:Experiment",
                    namespaces=NSMAP)
    if ours:
        e = ours[0]
        where = f"{path}:{e.sourceline}"
        try:
            if e.get("stepSize") is not None:
                ex.step_size = float(e.get("stepSize"))
            if e.get("algorithm") is not None:
                ex.algorithm = e.get("algorithm")
            if e.get("extrapolation") is not None:
                ex.extrapolation = int(e.get("extrapolation"))
            if e.get("recordInterval") is not None:
                ex.record_interval = float(e.get("recordInterval"))
            for field, (attr, parse) in _EXTRA.items():
                if e.get(attr) is not None:
                    setattr(ex, field, parse(e.get(attr)))
        except ValueError as exc:
            raise SSPError(f"{where}: {exc}") from None
        if ex.extrapolation not in EXTRAPOLATIONS:
            raise SSPError(f"{where}: extrapolation = {ex.extrapolation}; allowed: 0, 1")
    try:
        ex.validate()
    except ScenarioError as exc:
        raise SSPError(f"{path}: {exc}") from None
    return ex


__all__ = ["write_ssp", "read_ssp", "build_ssd", "validate_ssd", "validate_ssp", "ssd_problems",
           "ssd_schema", "SSPError", "PARAMETER_SET", "SCHEMA_DIR", "power_bonds_of"]

"""Native FMI 2.0 co-simulation FMUs from CasADi functions (no Python at run time).

A model is a list of :class:`Variable` specs plus CasADi functions following the
calling convention of ``c/fmi2_cs_wrapper.h``:

* ``init(P) -> (S, status)`` once, when initialisation ends;
* ``output(P, S, U, t) -> (Y, status)`` at every communication point (and after new
  inputs: direct feedthrough);
* optional ``update(P, S, U, t, dt) -> (S_next, status)`` in ``fmi2DoStep``.

``P`` holds the Real parameters in declaration order followed by the index of each
String parameter's value in its ``choices``; ``U``/``Y`` the inputs/outputs in
declaration order. Status 0 is success, k > 0 selects ``messages[k-1]`` (which should
name the variables involved); from ``output``, ``WARNING_BASE + k`` is warning k of
``warnings`` (logged once with the value of its output, the largest value at the end). Anything CasADi can code-generate fits, in particular
``casadi.interpolant`` tables, so the ports stay fixed when the physics behind them
changes.

The build: CasADi C code (``casadi_real=double``) + the generated glue header
``fmu_model.h`` (variable tables) + the generic wrapper, compiled by gcc into
``binaries/linux64/<id>.so`` and, where mingw-w64 is installed, into
``binaries/win64/<id>.dll``; the sources are shipped under ``sources/`` (listed in
``<SourceFiles>``, so ``fmpy compile`` builds the FMU for another platform); the
modelDescription.xml is written with lxml, GUID derived from the content.
"""
from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import shutil
import tempfile
import uuid
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from lxml import etree

from ..cbuild.compiler import (CFLAGS, WIN64_CC, WIN64_CFLAGS, _start_compile, _start_win64, _wait,  # noqa: F401
                               compile_shared, compile_win64)
from .units import UNITS, unit_definitions_xml

C_DIR = Path(__file__).with_name("c")
WRAPPER_C = C_DIR / "fmi2_cs_wrapper.c"
WRAPPER_H = C_DIR / "fmi2_cs_wrapper.h"
_GUID_NS = uuid.UUID("5b1f0a4e-7c55-4a53-9a7e-0c0511fa2f01")


@dataclass(frozen=True)
class Variable:
    """One FMI scalar variable. ``start`` is a float, or a str for a String parameter
    whose allowed values are ``choices`` (no choices: free text, e.g. a file name; fixed,
    read by the model's own C code). Parameters default to ``fixed``."""
    name: str
    causality: str                      # "parameter" | "input" | "output"
    start: float | str
    description: str
    unit: str | None = None
    display_unit: str | None = None
    min: float | None = None
    max: float | None = None
    variability: str | None = None      # "fixed" | "tunable" (parameters only)
    choices: tuple[str, ...] = ()
    integer: bool = False               # an FMI Integer (parameters and inputs; no unit)

    @property
    def is_string(self) -> bool:
        return isinstance(self.start, str)

    @property
    def is_text(self) -> bool:
        return self.is_string and not self.choices


@dataclass
class NativeModel:
    identifier: str
    description: str
    variables: list[Variable]
    init: object                        # casadi.Function
    output: object
    update: object | None = None
    messages: tuple[str, ...] = ()
    #: (message, output name) per model warning: ``output`` returns status
    #: ``WARNING_BASE + k`` for warning k (see :func:`warning_status`)
    warnings: tuple[tuple[str, str], ...] = ()
    default_experiment: tuple[float, float, float] = (0.0, 1.0, 1e-3)  # start, stop, step (s)
    version: str = "0.1.0"
    author: str = "cosimshaft"
    extra_sources: dict[str, str] = field(default_factory=dict)  # name -> text, shipped in sources/
    #: the model's own C (name -> text), compiled with the wrapper; it may include
    #: "fmu_params.h" (P_<name>/S_<name> positions, ``c_defines``, MODEL_N_DATA)
    c_sources: dict[str, str] = field(default_factory=dict)
    c_defines: dict[str, int | float] = field(default_factory=dict)
    #: model data D (see c/fmi2_cs_wrapper.h): its length and the C function that fills it;
    #: the CasADi functions then take D as their last argument
    data_size: int = 0
    data_loader: str | None = None
    #: init takes the inputs: init(P, U[, D])
    init_inputs: bool = False
    #: fmi2DoStep in the model's own C (name of a function with CasADi's calling convention
    #: and a <name>_work; ``update`` then stays None); ``n_state`` then from ``init``
    c_update: str | None = None
    #: further CasADi functions generated beside the model's (called by its own C)
    extra_functions: list = field(default_factory=list)

    # ---- layouts of P, U, Y ----
    def reals(self) -> list[Variable]:
        return [v for v in self.variables if not v.is_string]

    def strings(self) -> list[Variable]:
        return [v for v in self.variables if v.is_string]

    def param_names(self) -> list[str]:
        return ([v.name for v in self.reals() if v.causality == "parameter"]
                + [v.name for v in self.strings()])

    def input_names(self) -> list[str]:
        return [v.name for v in self.reals() if v.causality == "input"]

    def output_names(self) -> list[str]:
        return [v.name for v in self.reals() if v.causality == "output"]

    def value_reference(self, name: str) -> int:
        reals = self.reals()
        for i, v in enumerate(reals):
            if v.name == name:
                return i
        for j, v in enumerate(self.strings()):
            if v.name == name:
                return len(reals) + j
        raise KeyError(name)

    @property
    def n_state(self) -> int:
        return int(self.init.size1_out(0) * self.init.size2_out(0))


#: output status of model warning k: WARNING_BASE + k (c/fmi2_cs_wrapper.h)
WARNING_BASE = 1000


def warning_status(k: int) -> int:
    """The ``output`` status that raises model warning ``k`` (0-based in ``warnings``)."""
    return WARNING_BASE + k + 1


def first_violated(rules):
    """The status of a list of rules ``(violated, ...)`` (CasADi conditions first): 0 when
    none is violated, else k + 1 for the first violated rule k (its message is
    ``messages[k]``)."""
    import casadi as ca
    status = 0
    for k in reversed(range(len(rules))):
        status = ca.if_else(rules[k][0], k + 1, status)
    return status


# ---- checks --------------------------------------------------------------------------
def check_model(m: NativeModel) -> None:
    """Raise ValueError when the variables and the functions do not fit together."""
    names = [v.name for v in m.variables]
    if len(set(names)) != len(names):
        raise ValueError(f"{m.identifier}: duplicate variable names")
    for v in m.variables:
        if v.causality not in ("parameter", "input", "output"):
            raise ValueError(f"{v.name}: causality {v.causality!r}")
        if v.unit is not None and v.unit not in UNITS:
            raise ValueError(f"{v.name}: unknown unit {v.unit!r}")
        if v.display_unit is not None and v.display_unit not in UNITS[v.unit][1]:
            raise ValueError(f"{v.name}: {v.display_unit!r} is no display unit of {v.unit!r}")
        if v.is_text:
            if v.causality != "parameter" or (v.variability or "fixed") != "fixed" or not v.start.isascii():
                raise ValueError(f"{v.name}: a free-text String is a fixed parameter with an ASCII start")
        elif v.is_string:
            if v.causality != "parameter" or v.start not in v.choices:
                raise ValueError(f"{v.name}: String variables must be parameters with start in choices")
            if any("%" in c or '"' in c for c in v.choices):
                raise ValueError(f"{v.name}: choices may not contain % or quotes")
        elif not math.isfinite(v.start):
            raise ValueError(f"{v.name}: start {v.start!r} is not finite")
        elif v.integer and (v.start != int(v.start) or v.unit or v.causality == "output"):
            raise ValueError(f"{v.name}: an Integer has an integral start, no unit and is no output")
        elif (v.min is not None and v.start < v.min) or (v.max is not None and v.start > v.max):
            raise ValueError(f"{v.name}: start {v.start} outside [{v.min}, {v.max}]")
    if (m.data_size > 0) != (m.data_loader is not None):
        raise ValueError(f"{m.identifier}: data_size and data_loader go together")
    nP, nU, nY, nS = len(m.param_names()), len(m.input_names()), len(m.output_names()), m.n_state
    D = [m.data_size] if m.data_size else []
    expect = {"init": (m.init, [nP, *([nU] if m.init_inputs else []), *D], [nS, 1]),
              "output": (m.output, [nP, nS, nU, 1, *D], [nY, 1])}
    if m.update is not None and m.c_update:
        raise ValueError(f"{m.identifier}: update or c_update, not both")
    if m.update is not None:
        expect["update"] = (m.update, [nP, nS, nU, 1, 1, *D], [nS, 1])
    for key, (f, ins, outs) in expect.items():
        got_in = [f.numel_in(i) for i in range(f.n_in())]
        got_out = [f.numel_out(i) for i in range(f.n_out())]
        if got_in != ins or got_out != outs:
            raise ValueError(f"{m.identifier}.{key}: inputs {got_in} / outputs {got_out}, "
                             f"expected {ins} / {outs} (P, S, U, t[, dt][, D]) -> (.., status)")
    if any("%" in s for s in m.messages + tuple(w for w, _ in m.warnings)):
        raise ValueError("messages may not contain %")
    unknown = [o for _, o in m.warnings if o not in m.output_names()]
    if unknown:
        raise ValueError(f"{m.identifier}: warnings report {unknown}, which are not outputs")


# ---- code generation -------------------------------------------------------------------
def _renamed_dense(f, name: str):
    """Copy of ``f`` named ``name`` whose outputs are dense (the wrapper reads plain
    arrays; CasADi would otherwise skip structural zeros)."""
    import casadi as ca
    ins = f.sx_in() if f.is_a("SXFunction") else f.mx_in()
    outs = [ca.densify(o) for o in f.call(ins)]
    return ca.Function(name, ins, outs)


def casadi_c(filename: str, functions, out_dir: Path, **options) -> tuple[Path, Path]:
    """CasADi-generated C (with header) of ``functions`` as ``out_dir/filename``, the
    header beside it; ``options`` add to the code generator's (e.g. casadi_int)."""
    import casadi as ca
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cg = ca.CodeGenerator(filename, {"with_header": True, "casadi_real": "double", **options})
    for f in functions:
        cg.add(f)
    cg.generate(str(out_dir) + "/")
    c = out_dir / filename
    return c, c.with_suffix(".h")


def generate_c(m: NativeModel, build_dir: Path) -> tuple[Path, Path]:
    """CasADi C code for the model functions: ``<id>_model.c`` and ``.h``."""
    fns = [_renamed_dense(getattr(m, key), f"{m.identifier}_{key}")
           for key in ("init", "output", "update") if getattr(m, key) is not None]
    return casadi_c(f"{m.identifier}_model.c", fns + list(m.extra_functions), build_dir)


def _c_str(s: str) -> str:
    return json.dumps(s, ensure_ascii=True)  # a valid C string literal for ASCII text


def _c_num(x: float | None, default: str) -> str:
    return default if x is None else repr(float(x))


def _c_literal(v) -> str:
    """A define's value: an integer as such, any other number as a double literal."""
    return repr(float(v)) if isinstance(v, float) else str(int(v))


def params_header(m: NativeModel) -> str:
    """Text of ``fmu_params.h``: where each parameter sits in P (``P_<name>``), each String
    among the Strings (``S_<name>``), the model's own constants and its data function;
    for the model's own C (``c_sources``) as well as the wrapper."""
    lines = [f"/* {m.identifier}: parameter layout (generated by cosimshaft.fmubuild.native). */",
             "#ifndef FMU_PARAMS_H", "#define FMU_PARAMS_H", '#include "fmi2_cs_wrapper.h"', ""]
    lines += [f"#define P_{n} {k}" for k, n in enumerate(m.param_names()) if n.isidentifier()]
    lines += [f"#define S_{v.name} {j}" for j, v in enumerate(m.strings()) if v.name.isidentifier()]
    lines += [f"#define {k} {_c_literal(v)}" for k, v in m.c_defines.items()]
    if m.c_update:
        lines += [f'#include "{m.identifier}_model.h"', f"#define MODEL_UPDATE {m.c_update}",
                  f"int {m.c_update}(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);",
                  f"int {m.c_update}_work(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);"]
    if m.data_loader:
        lines += [f"#define MODEL_N_DATA {m.data_size}", f"#define MODEL_LOAD_DATA {m.data_loader}",
                  f"int {m.data_loader}(const double *P, const char *const *strings, const char *resource_dir,",
                  "                  double *D, char *err, size_t n_err);"]
    return "\n".join(lines + ["#endif", ""])


def glue_header(m: NativeModel, guid: str) -> str:
    """Text of ``fmu_model.h``: the variable tables the generic wrapper reads."""
    reals, strings = m.reals(), m.strings()
    caus = {"parameter": "FMU_PARAMETER", "input": "FMU_INPUT", "output": "FMU_OUTPUT"}
    lines = [
        f"/* {m.identifier}: variable tables for the generic FMI 2.0 CS wrapper (generated by",
        " * cosimshaft.fmubuild.native; value reference of a Real = its index here). */",
        "#ifndef FMU_MODEL_H", "#define FMU_MODEL_H", "#include <math.h>",
        '#include "fmi2_cs_wrapper.h"', '#include "fmu_params.h"', f'#include "{m.identifier}_model.h"', "",
        f"#define MODEL_IDENTIFIER {_c_str(m.identifier)}",
        f"#define MODEL_GUID {_c_str(guid)}",
        f"#define MODEL_N_REALS {len(reals)}",
        f"#define MODEL_N_STRINGS {len(strings)}",
        f"#define MODEL_N_TEXTS {sum(v.is_text for v in strings)}",
        f"#define MODEL_N_PARAMS {sum(v.causality == 'parameter' for v in reals)}",
        f"#define MODEL_N_INPUTS {len(m.input_names())}",
        f"#define MODEL_N_OUTPUTS {len(m.output_names())}",
        f"#define MODEL_N_STATE {m.n_state}",
        f"#define MODEL_INIT {m.identifier}_init",
        f"#define MODEL_OUTPUT {m.identifier}_output",
    ]
    if m.update is not None:
        lines.append(f"#define MODEL_UPDATE {m.identifier}_update")
    if m.init_inputs:
        lines.append("#define MODEL_INIT_INPUTS 1")
    lines += ["", "static const fmu_real_var MODEL_REALS[MODEL_N_REALS] = {"]
    for v in reals:
        fixed = int(v.causality == "parameter" and (v.variability or "fixed") == "fixed")
        lines.append(f"    {{{_c_str(v.name)}, {caus[v.causality]}, {fixed}, {float(v.start)!r}, "
                     f"{_c_num(v.min, '-INFINITY')}, {_c_num(v.max, 'INFINITY')}, {_c_str(v.unit or '')}, "
                     f"{int(v.integer)}}},")
    lines.append("};")
    for j, v in enumerate(strings):
        if v.choices:
            lines.append(f"static const char *const MODEL_CHOICES_{j}[] = {{"
                         + ", ".join(_c_str(c) for c in v.choices) + ", 0};")
    if strings:
        lines.append("static const fmu_string_var MODEL_STRINGS[MODEL_N_STRINGS] = {")
        for j, v in enumerate(strings):
            fixed = int((v.variability or "fixed") == "fixed")
            choices = (f"{v.choices.index(v.start)}, MODEL_CHOICES_{j}, 0" if v.choices
                       else f"0, 0, {_c_str(v.start)}")
            lines.append(f"    {{{_c_str(v.name)}, {len(reals) + j}, {fixed}, {choices}}},")
        lines.append("};")
    else:
        lines.append("static const fmu_string_var MODEL_STRINGS[1] = {{0, 0, 0, 0, 0, 0}};")
    msgs = m.messages or ("(no message)",)
    lines.append(f"#define MODEL_N_MESSAGES {len(m.messages)}")
    lines.append("static const char *const MODEL_MESSAGES[] = {")
    lines += [f"    {_c_str(s)}," for s in msgs]
    lines += ["};"]
    warns = m.warnings or (("(no warning)", m.output_names()[0] if m.output_names() else ""),)
    lines.append(f"#define MODEL_N_WARNINGS {len(m.warnings)}")
    lines.append("static const char *const MODEL_WARNINGS[] = {" + ", ".join(_c_str(w) for w, _ in warns) + "};")
    lines.append("static const char *const MODEL_WARNING_NAME[] = {" + ", ".join(_c_str(o) for _, o in warns) + "};")
    outs = m.output_names()
    lines.append("static const int MODEL_WARNING_OUTPUT[] = {"
                 + ", ".join(str(outs.index(o) if o in outs else 0) for _, o in warns) + "};")
    lines += ["#endif", ""]
    return "\n".join(lines)


def fmi_headers_dir() -> Path:
    """FMI 2.0 headers bundled with fmpy (fmi2Functions.h, ...)."""
    import fmpy
    return Path(fmpy.__file__).parent / "c-code"


def _built_guid(fmu: Path) -> str | None:
    """GUID of an existing FMU and whether it ships what a build here would (win64 too)."""
    try:
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            guid = etree.fromstring(z.read("modelDescription.xml")).get("guid")
    except (OSError, KeyError, zipfile.BadZipFile, etree.XMLSyntaxError):
        return None
    has_win64 = any(n.startswith("binaries/win64/") for n in names)
    return guid if has_win64 == (shutil.which(WIN64_CC) is not None) else None


# ---- modelDescription ---------------------------------------------------------------------
def _fmt(x: float) -> str:
    return f"{float(x):.17g}"


def model_description(m: NativeModel, guid: str, source_files: Sequence[str]) -> etree._Element:
    root = etree.Element("fmiModelDescription", fmiVersion="2.0", modelName=m.identifier, guid=guid,
                         description=m.description, author=m.author, version=m.version,
                         generationTool="cosimshaft.fmubuild.native",
                         variableNamingConvention="flat", numberOfEventIndicators="0")
    cs = etree.SubElement(root, "CoSimulation", modelIdentifier=m.identifier,
                          needsExecutionTool="false",
                          canHandleVariableCommunicationStepSize="true",
                          canInterpolateInputs="false", maxOutputDerivativeOrder="0",
                          canRunAsynchronuously="false",
                          canBeInstantiatedOnlyOncePerProcess="false",
                          canNotUseMemoryManagementFunctions="true",
                          canGetAndSetFMUstate="true", canSerializeFMUstate="true",
                          providesDirectionalDerivative="false")
    sf = etree.SubElement(cs, "SourceFiles")
    for name in source_files:
        etree.SubElement(sf, "File", name=name)
    used = {v.unit for v in m.variables if v.unit}
    if used:
        root.append(unit_definitions_xml(used))
    cats = etree.SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "errors: invalid parameters, inputs, calls, model failures"),
                       ("logStatusWarning", "warnings"), ("logAll", "debug messages")):
        etree.SubElement(cats, "Category", name=name, description=text)
    t0, t1, dt = m.default_experiment
    etree.SubElement(root, "DefaultExperiment", startTime=_fmt(t0), stopTime=_fmt(t1), stepSize=_fmt(dt))
    mv = etree.SubElement(root, "ModelVariables")
    ordered = m.reals() + m.strings()  # list order = value-reference order
    outputs = []
    for idx, v in enumerate(ordered, start=1):
        attrs = {"name": v.name, "valueReference": str(m.value_reference(v.name)),
                 "description": v.description, "causality": v.causality}
        if v.causality == "parameter":
            attrs["variability"] = v.variability or "fixed"
        else:
            attrs["variability"] = "continuous"
        if v.causality == "output":
            # computed when initialisation ends (fmi2ExitInitializationMode), so no start
            attrs["initial"] = "calculated"
            outputs.append(idx)
        sv = etree.SubElement(mv, "ScalarVariable", **attrs)
        if v.is_string:
            etree.SubElement(sv, "String", start=v.start)
            continue
        if v.integer:
            typ = etree.SubElement(sv, "Integer")
            for key in ("min", "max", "start"):
                if getattr(v, key) is not None:
                    typ.set(key, str(int(getattr(v, key))))
            continue
        typ = etree.SubElement(sv, "Real")
        if v.unit:
            typ.set("unit", v.unit)
        if v.display_unit:
            typ.set("displayUnit", v.display_unit)
        if v.min is not None:
            typ.set("min", _fmt(v.min))
        if v.max is not None:
            typ.set("max", _fmt(v.max))
        if v.causality != "output":
            typ.set("start", _fmt(v.start))
    ms = etree.SubElement(root, "ModelStructure")
    out = etree.SubElement(ms, "Outputs")
    index = {v.name: k for k, v in enumerate(ordered, start=1)}
    inputs = m.input_names()
    for idx, deps in zip(outputs, output_dependencies(m)):
        etree.SubElement(out, "Unknown", index=str(idx),
                         dependencies=" ".join(str(index[inputs[j]]) for j in deps))
    # every output is calculated during initialisation, from all parameters and inputs
    # (no dependencies attribute: depends on every known)
    initial = etree.SubElement(ms, "InitialUnknowns")
    for idx in outputs:
        etree.SubElement(initial, "Unknown", index=str(idx))
    return root


def output_dependencies(m: NativeModel) -> list[list[int]]:
    """For each output, the inputs (positions in U) it depends on directly: the structural
    sparsity of d output / d U of the model's output function (conservative: a branch not
    taken still counts). Empty: the output changes only in fmi2DoStep, so a master need
    not assume direct feedthrough."""
    rows, cols = m.output.sparsity_jac(2, 0).get_triplet()
    deps = [set() for _ in m.output_names()]
    for i, j in zip(rows, cols):
        deps[i].add(j)
    return [sorted(d) for d in deps]


# ---- the build --------------------------------------------------------------------------
def build_native_fmu(m: NativeModel, out_dir: Path, build_dir: Path | None = None,
                     cc: str = "gcc") -> Path:
    """Generate, compile and zip ``<out_dir>/<identifier>.fmu``; returns its path.
    Intermediate files go to ``build_dir`` (kept) or to a temporary directory."""
    check_model(m)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if build_dir is None:
        with tempfile.TemporaryDirectory(prefix=f"cosimshaft_{m.identifier}_") as tmp:
            return _build(m, out_dir, Path(tmp), cc)
    build_dir = Path(build_dir)
    if build_dir.exists():
        shutil.rmtree(build_dir)
    return _build(m, out_dir, build_dir, cc)


def _build(m: NativeModel, out_dir: Path, build_dir: Path, cc: str) -> Path:
    src = build_dir / "sources"
    model_c, _ = generate_c(m, src)
    shutil.copy(WRAPPER_C, src / WRAPPER_C.name)
    shutil.copy(WRAPPER_H, src / WRAPPER_H.name)
    for name, text in {**m.extra_sources, **m.c_sources}.items():
        (src / name).write_text(text)
    own_c = [src / name for name in m.c_sources]
    (src / "fmu_params.h").write_text(params_header(m))
    # content-derived GUID: the same model always gives the same FMU
    digest = hashlib.sha256()
    for p in (model_c, src / WRAPPER_C.name, src / WRAPPER_H.name, src / "fmu_params.h", *own_c):
        digest.update(p.read_bytes())
    digest.update(repr([(v, m.messages, m.warnings, m.default_experiment, m.c_defines)
                        for v in m.variables]).encode())
    digest.update(repr((CFLAGS, WIN64_CFLAGS)).encode())
    guid = "{" + str(uuid.uuid5(_GUID_NS, digest.hexdigest())) + "}"
    fmu = out_dir / f"{m.identifier}.fmu"
    if _built_guid(fmu) == guid:        # the same sources: the FMU is up to date
        return fmu
    (src / "fmu_model.h").write_text(glue_header(m, guid))
    binary = build_dir / "binaries" / "linux64" / f"{m.identifier}.so"
    binary.parent.mkdir(parents=True)
    sources, includes = [src / WRAPPER_C.name, model_c, *own_c], [src, fmi_headers_dir()]
    # both platforms at once (the crank train's generated C takes ~40 s per compiler)
    jobs = [_start_compile(sources, includes, binary, cc, ("-lm",), CFLAGS),
            _start_win64(sources, includes, build_dir / "binaries" / "win64" / f"{m.identifier}.dll")]
    binaries = [_wait(j) for j in jobs if j]
    md = model_description(m, guid, [p.name for p in sources])
    md_bytes = etree.tostring(md, pretty_print=True, xml_declaration=True, encoding="UTF-8")
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md_bytes)
        for b in binaries:
            z.write(b, f"binaries/{b.parent.name}/{b.name}")
        for p in sorted(src.iterdir()):
            z.write(p, f"sources/{p.name}")
    return fmu


def load_definition(path: Path):
    """Import an FMU definition file (``fmus/<name>/model.py``) by path."""
    path = Path(path)
    spec = importlib.util.spec_from_file_location(f"cosimshaft_fmudef_{path.parent.name}", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod



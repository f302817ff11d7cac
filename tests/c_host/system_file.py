"""The system file of tests/c_host/fmi2_system.c, written from an SSP.

The route is the requirement's ("the whole system, as SSP, in a C host"): a
:class:`cosimshaft.cosim.system.System` is exported by ``write_ssp`` and this module
reads that archive back with lxml, not the System: the FMUs from its ``resources/``
(unzipped with ``fmpy.extract``), components, parameter bindings and connections from its
``SystemStructure.ssd``, the experiment from its ``ssd:DefaultExperiment`` (start, stop)
and the ``org.cosimshaft.experiment`` annotation (step size, algorithm, extrapolation,
record interval). Names become value references through each FMU's modelDescription
(``fmpy.read_model_description``). The C host parses nothing but the plain lines below
(its header comment documents them)::

    experiment START STOP STEP [RECORD_EVERY]
    fmu NAME MODEL_IDENTIFIER GUID UNZIPPED_DIR
    real|integer|boolean|string NAME VR VALUE
    connect SRC_NAME SRC_VR DST_NAME DST_VR
    record NAME VR LABEL

The host is a Jacobi master that holds inputs over a step: an SSP whose experiment asks
for another algorithm, or for extrapolation on any connection, is refused rather than run
differently. Recorded by default: every Real output of every component, in component
order, labelled ``component.variable`` — what our Master records.
"""
from __future__ import annotations

import math
import zipfile
from pathlib import Path

from fmpy import extract, read_model_description
from lxml import etree

from cosimshaft.cosim.ssp import CONNECTION_ANNOTATION, EXPERIMENT_ANNOTATION, NSMAP, SSD_NAME, write_ssp

_KEYWORD = {"Real": "real", "Integer": "integer", "Enumeration": "integer", "Boolean": "boolean",
            "String": "string"}


def _real(x: float) -> str:
    x = float(x)
    if math.isnan(x) or math.isinf(x):
        raise ValueError(f"{x!r} is not a finite number")
    return repr(x)                       # shortest text that strtod reads back to the same double


def _one_line(text: str, what: str) -> str:
    if "\n" in text or "\r" in text:
        raise ValueError(f"{what}: {text!r} holds a line break; the system file is one item a line")
    return text


def write_system_file(system, fmu_dir, path, work_dir, records: list[str] | None = None) -> list[str]:
    """``system`` as SSP (``work_dir/<name>.ssp``), then as the host's system file at ``path``
    (FMUs unzipped under ``work_dir/fmus``). Returns the recorded labels in CSV order."""
    work_dir = Path(work_dir)
    ssp = write_ssp(system, work_dir / f"{system.name}.ssp", fmu_dir)
    return ssp_to_system_file(ssp, path, work_dir / "fmus", records)


def ssp_to_system_file(ssp, path, unzip_dir, records: list[str] | None = None) -> list[str]:
    """The host's system file at ``path`` from the SSP archive ``ssp``; its FMUs are unzipped
    into ``unzip_dir/<archive name>/``. ``records``: ``component.variable`` names of Reals
    (default: every Real output). Returns the recorded labels in CSV order."""
    ssp, unzip_dir = Path(ssp), Path(unzip_dir)
    with zipfile.ZipFile(ssp) as z:
        root = etree.fromstring(z.read(SSD_NAME))
        sources = {el.get("source") for el in root.iterfind(".//ssd:Component", NSMAP)}
        unzipped = {}
        for src in sorted(sources):
            fmu = unzip_dir / Path(src).name
            fmu.parent.mkdir(parents=True, exist_ok=True)
            fmu.write_bytes(z.read(src))
            unzipped[src] = (Path(extract(str(fmu), unzipdir=str(unzip_dir / Path(src).stem))).resolve(),
                             read_model_description(str(fmu)))

    lines = [f"# {ssp.name}: {root.get('name')} (written by tests/c_host/system_file.py)"]
    lines.append(_experiment(root))
    comps = root.findall("ssd:System/ssd:Elements/ssd:Component", NSMAP)
    variables = {}
    for comp in comps:
        name = comp.get("name")
        folder, md = unzipped[comp.get("source")]
        variables[name] = {v.name: v for v in md.modelVariables}
        lines.append(f"fmu {name} {md.coSimulation.modelIdentifier} {md.guid} {folder}")
    for comp in comps:
        name = comp.get("name")
        for p in comp.iterfind("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                               "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NSMAP):
            var = variables[name].get(p.get("name"))
            if var is None:
                raise ValueError(f"{ssp}: {name} has no variable {p.get('name')!r}")
            text = p[0].get("value")
            kind = _KEYWORD[var.type]
            if kind == "real":
                text = _real(float(text))
            elif kind == "integer":
                text = str(int(text))
            elif kind == "boolean":
                text = "1" if text.strip() in ("true", "1") else "0"
            else:
                text = _one_line(text, f"{name}.{var.name}")
            lines.append(f"{kind} {name} {var.valueReference} {text}")
    for c in root.iterfind("ssd:System/ssd:Connections/ssd:Connection", NSMAP):
        sc, sv, dc, dv = (c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        src, dst = variables[sc][sv], variables[dc][dv]
        if not (src.causality == "output" and src.type == "Real" and dst.causality == "input"
                and dst.type == "Real"):
            raise ValueError(f"{ssp}: {sc}.{sv} -> {dc}.{dv} is not a Real output to a Real input")
        for x in c.xpath(f"ssd:Annotations/ssc:Annotation[@type='{CONNECTION_ANNOTATION}']/cs:Connection",
                         namespaces=NSMAP):
            if int(x.get("extrapolation")) != 0:
                raise ValueError(f"{ssp}: {sc}.{sv} -> {dc}.{dv} asks for extrapolation; the C host "
                                 "holds inputs over a step")
        lines.append(f"connect {sc} {src.valueReference} {dc} {dst.valueReference}")
    if records is None:
        records = [f"{c.get('name')}.{v.name}" for c in comps for v in variables[c.get("name")].values()
                   if v.causality == "output" and v.type == "Real"]
    for label in records:
        comp, var = label.split(".", 1)
        v = variables[comp][var]
        if v.type != "Real":
            raise ValueError(f"{label} is a {v.type}; the host records Reals")
        lines.append(f"record {comp} {v.valueReference} {label}")
    Path(path).write_text("\n".join(lines) + "\n")
    return list(records)


def _experiment(root) -> str:
    de = root.find("ssd:DefaultExperiment", NSMAP)
    if de is None:
        raise ValueError("the SSD has no DefaultExperiment")
    ex = de.find(f"ssd:Annotations/ssc:Annotation[@type='{EXPERIMENT_ANNOTATION}']/cs:Experiment", NSMAP)
    if ex is None:
        raise ValueError(f"the SSD has no {EXPERIMENT_ANNOTATION} annotation (step size)")
    algorithm, extrapolation = ex.get("algorithm", "jacobi"), int(ex.get("extrapolation", "0"))
    if algorithm != "jacobi" or extrapolation != 0:
        raise ValueError(f"algorithm = {algorithm!r}, extrapolation = {extrapolation}: the C host runs "
                         "Jacobi with inputs held (algorithm 'jacobi', extrapolation 0)")
    start, stop, step = float(de.get("startTime", "0")), float(de.get("stopTime")), float(ex.get("stepSize"))
    every = 1
    if ex.get("recordInterval") is not None:
        every = max(1, int(round(float(ex.get("recordInterval")) / step)))    # as the Master
    return f"experiment {_real(start)} {_real(stop)} {_real(step)} {every}"

"""The FMUs' own definitions where the reference shares them: the bearing's model (its
film function, parameters and initialisation, whatever its coefficient source) and the
output units every FMU declares, so the reference's units are the co-simulation's.

The definitions are the files ``fmus/<name>/model.py`` (installed as
``cosimshaft.fmu_definitions``, not importable modules), loaded once per process through
:func:`cosimshaft.fmubuild.native.load_definition`.
"""
from __future__ import annotations

from functools import cache

from cosimshaft import fmu_definitions

from ..cosim.system import ScenarioError
from ..fmubuild.native import load_definition


@cache
def definition(folder: str):
    """The definition module ``fmus/<folder>/model.py``, loaded once."""
    path = fmu_definitions.SOURCES / folder / "model.py"
    if not path.exists():
        raise ScenarioError(f"monolithic reference: {folder}/model.py not found beside the package ({path})")
    return load_definition(path)


@cache
def bearing_model():
    """The bearing FMU's model (variables, ``init``, ``output``): the one function
    through which the reference evaluates the film, whatever its coefficient source."""
    return definition("oilfilm_bearing").make_model()


@cache
def output_units(folder: str) -> dict[str, str]:
    """``{output name: unit}`` of an FMU as its definition declares them ("" without)."""
    variables = bearing_model().variables if folder == "oilfilm_bearing" else definition(folder).variables()
    return {v.name: v.unit or "" for v in variables if v.causality == "output"}

"""The co-simulation master: :class:`Master` runs a :class:`System` with the coupling
algorithm its experiment names.

``Master(system, fmu_dir, …)`` is a thin facade over the pieces (and re-exports the
names other modules import from here):

* :class:`~cosimshaft.cosim.execution.Execution` (``execution.py``): instantiation,
  wiring, consistent initialisation, the clock, recording, signals, results;
* :class:`~cosimshaft.cosim.algorithm.Algorithm` (``algorithm.py``), the interface the
  execution steps through — ``initialize(execution)``, ``do_step(t, h)`` → accepted, or
  rejected with a reason — and its sibling implementations:
  :class:`~cosimshaft.cosim.fixed_step.FixedStepAlgorithm` (jacobi, gauss-seidel; its
  compiled loop in ``compiled_loop.py``),
  :class:`~cosimshaft.cosim.iterative.IterativeAlgorithm`,
  :class:`~cosimshaft.cosim.variable_step.VariableStepAlgorithm`,
  :class:`~cosimshaft.cosim.multirate.MultirateAlgorithm`;
* ``inputs.py`` (the input gathering), ``errors.py`` (the errors and their messages),
  ``instance.py`` (an FMU instance, its step call, saved states) and ``fmu_loading.py``
  (finding, unzipping and loading FMUs once per process).
"""
from __future__ import annotations

from pathlib import Path

from .algorithm import ACCEPTED, Algorithm, StepOutcome
from .errors import MasterError, RunInterrupted, StepDiscarded, not_finite, step_failure
from .execution import PREALLOCATED_ROWS, Execution
from .execution import _physical_memory  # noqa: F401  (re-exported)
from .fixed_step import FixedStepAlgorithm
from .fmu_loading import PYTHONFMU_LOADED, extracted, load_instance, remove_extracted, resolve_fmu
from .fmu_loading import _EXTRACTED, _LOADED, _extracted, _unload_libraries  # noqa: F401  (re-exported)
from .instance import Instance, States
from .iterative import IterativeAlgorithm
from .multirate import MultirateAlgorithm
from .results import Result
from .system import ScenarioError, System
from .variable_step import VariableStepAlgorithm

__all__ = [
    "ACCEPTED", "Algorithm", "Execution", "FixedStepAlgorithm", "Instance", "IterativeAlgorithm", "Master",
    "MasterError", "MultirateAlgorithm", "PREALLOCATED_ROWS", "PYTHONFMU_LOADED", "RunInterrupted",
    "ScenarioError", "StepDiscarded", "StepOutcome", "States", "VariableStepAlgorithm", "algorithm_for",
    "extracted", "load_instance", "not_finite", "remove_extracted", "resolve_fmu", "simulate", "step_failure",
]

#: the former name of :class:`~cosimshaft.cosim.instance.Instance`
_Instance = Instance

#: ``experiment.algorithm`` → the algorithm class
ALGORITHM_CLASSES: dict[str, type[Algorithm]] = {
    "jacobi": FixedStepAlgorithm,
    "gauss-seidel": FixedStepAlgorithm,
    "iterative": IterativeAlgorithm,
    "variable-step": VariableStepAlgorithm,
    "multirate": MultirateAlgorithm,
}


def algorithm_for(name: str) -> Algorithm:
    """A new algorithm for ``experiment.algorithm = name``."""
    try:
        return ALGORITHM_CLASSES[name]()
    except KeyError:
        raise ScenarioError(f"experiment: algorithm = {name!r}; allowed: {', '.join(ALGORITHM_CLASSES)}") from None


class Master(Execution):
    """Runs a :class:`System` with the algorithm ``system.experiment.algorithm`` names.

    Parameters
    ----------
    system : System
        What to run (validated here).
    fmu_dir : str or Path, optional
        Where component ``fmu`` names are looked up; None: the system's own FMU folder
        (an SSP archive's), then ``build/fmus`` of the working folder.
    progress : bool, optional
        Progress bar (None: on a terminal, for runs longer than a few seconds).
    init_propagation, discard_retries
        As for :class:`~cosimshaft.cosim.execution.Execution`.

    Attributes
    ----------
    algorithm : Algorithm
        The coupling algorithm (see :mod:`~cosimshaft.cosim.algorithm`).
    instances, Y, Y_prev, out_names, out_units, order, stats
        As for :class:`~cosimshaft.cosim.execution.Execution`.

    Raises
    ------
    ScenarioError
        The system is invalid, its algorithm unknown, or ``discard_retries`` not
        accepted (see :class:`~cosimshaft.cosim.execution.Execution`).

    See Also
    --------
    Execution : the same run with an algorithm of one's own choosing.
    """

    def __init__(self, system: System, fmu_dir: str | Path | None = None, progress: bool | None = None,
                 init_propagation: bool = True, discard_retries: int = 0):
        system.validate()
        super().__init__(system, algorithm_for(system.experiment.algorithm), fmu_dir, progress,
                         init_propagation, discard_retries)

    @property
    def needs_rollback(self) -> bool:
        """Does the algorithm roll FMUs back (needs canGetAndSetFMUstate)?

        Returns
        -------
        bool
            True for the iterative and variable-step algorithms.
        """
        return self.algorithm.needs_rollback

    @property
    def _stepping(self):
        """The FMUs in the order the algorithm's sweep calls them."""
        return self.algorithm.stepping

    @property
    def _gs(self) -> bool:
        return self.algorithm.gauss_seidel

    def _new_result(self) -> Result:
        # this module's PREALLOCATED_ROWS, read per run (a test lowers it to grow the record)
        return super()._new_result(PREALLOCATED_ROWS)


def simulate(system: System, fmu_dir=None, out_csv=None, progress=None) -> Result:
    """Run ``system`` with its experiment's algorithm; see :class:`Master`."""
    return Master(system, fmu_dir, progress).run(out_csv)

"""Fixed-step coupling: Jacobi or Gauss–Seidel, inputs held or extrapolated.

Jacobi: every FMU steps from the outputs of the previous communication point.
Gauss–Seidel: FMUs step in the execution's connection-graph order (sources first,
cycles broken at the component with most outputs consumed), each one seeing the outputs
already computed in this step. An input with extrapolation 1 gets the mid-step value of
its source (:func:`~cosimshaft.cosim.inputs.gather`).

The whole fixed-grid loop of this algorithm also runs compiled
(:mod:`~cosimshaft.cosim.compiled_loop`, the same FMI calls and arithmetic in C,
bit-identical records) where a C compiler is available.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from . import compiled_loop
from .algorithm import ACCEPTED, Algorithm, StepOutcome
from .errors import MasterError, step_failure
from .inputs import gather

if TYPE_CHECKING:
    from .execution import Execution
    from .instance import Instance
    from .results import Result


class FixedStepAlgorithm(Algorithm):
    """Jacobi or Gauss–Seidel communication steps of a fixed size (module docstring).

    Parameters
    ----------
    gauss_seidel : bool, optional
        Gauss–Seidel sweeps; None (default): ``experiment.algorithm == "gauss-seidel"``.

    Notes
    -----
    An fmi2Discard raises :class:`~cosimshaft.cosim.errors.StepDiscarded`, which the
    execution retries as substeps when given ``discard_retries``.
    """

    name = "jacobi"
    raises_step_discarded = True

    def __init__(self, gauss_seidel: bool | None = None):
        super().__init__()
        self._gauss_seidel = gauss_seidel

    def initialize(self, execution: Execution) -> None:
        self.execution = execution
        gs = self._gauss_seidel
        self.gauss_seidel = execution.system.experiment.algorithm == "gauss-seidel" if gs is None else gs
        self.name = "gauss-seidel" if self.gauss_seidel else "jacobi"
        order = execution.order if self.gauss_seidel else list(execution.instances)
        self.stepping = execution.set_stepping(order, self.gauss_seidel)

    def gather(self, inst: Instance) -> None:
        """The inputs of ``inst``: held, or the mid-step value of its source."""
        x = self.execution
        gather(inst, x.Y, x.Y_start, x.Y_prev, have_prev=x.have_prev, gauss_seidel=self.gauss_seidel)

    def do_step(self, t: float, h: float, t_end: float | None = None) -> StepOutcome:
        """One communication step from t to t + h (Jacobi or Gauss–Seidel)."""
        x = self.execution
        x.Y_start[:] = x.Y
        x.sweep(self.stepping, t, h, self.gather, self.gauss_seidel, self.step_error)
        x.check_finite(t + h)
        x.Y_prev[:] = x.Y_start
        x.have_prev = True
        return ACCEPTED

    def step_error(self, inst: Instance, t: float, h: float, exc: Exception) -> MasterError:
        """The exception for a failed step: fmi2Discard (retryable) or a failure."""
        n = self.execution.discard_retries
        hint = (f"still discarded after {n} halvings of the step" if n else
                "Master(..., discard_retries=n) retries with halved steps, algorithm = "
                "'variable-step' with smaller ones")
        return step_failure(inst, t, h, exc, discard_hint=hint)

    def fast_loop(self, execution: Execution, result: Result):
        """The compiled loop (:func:`compiled_loop.for_master`) for this very class; a
        subclass steps otherwise and runs the Python loop."""
        if type(self) is not FixedStepAlgorithm:
            return None
        return compiled_loop.for_master(execution, result)

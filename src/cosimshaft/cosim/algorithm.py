"""The coupling-algorithm interface an :class:`~cosimshaft.cosim.execution.Execution` runs.

As in libcosim (an ``execution`` holding an ``algorithm``), the execution owns the FMUs
(instantiation, wiring, consistent initialisation), the clock, the record, signals and
the results; an algorithm only decides how the FMUs get from one communication point
to the next. The implementations are siblings:

* :class:`~cosimshaft.cosim.fixed_step.FixedStepAlgorithm`: Jacobi or Gauss–Seidel,
  inputs held or extrapolated (and its compiled loop);
* :class:`~cosimshaft.cosim.iterative.IterativeAlgorithm`: each step iterated with rollback;
* :class:`~cosimshaft.cosim.variable_step.VariableStepAlgorithm`: error- or
  energy-controlled step with rollback;
* :class:`~cosimshaft.cosim.multirate.MultirateAlgorithm`: per-component step multiples.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .instance import Instance
    from .results import Result

# The interface names its user only in words (``execution``: the
# :class:`~cosimshaft.cosim.execution.Execution` running it): the execution imports this
# module, never the other way round.


@dataclass(frozen=True)
class StepOutcome:
    """What :meth:`Algorithm.do_step` did with the step it was asked for.

    Attributes
    ----------
    accepted : bool
        The FMUs are at t + h (or the point the step landed on); False: they were set
        back to t and the execution asks again (the algorithm has adapted its step).
    reason : str
        Why a step was rejected, or a remark on an accepted one (forced, unconverged).
    """

    accepted: bool
    reason: str = ""


#: the outcome of an ordinary accepted step
ACCEPTED = StepOutcome(True)


class Algorithm:
    """Base of the coupling algorithms: how the FMUs step from one communication point to
    the next. Parameters come from ``execution.system.experiment`` at :meth:`initialize`.

    Failures raise (a :class:`~cosimshaft.cosim.errors.MasterError`, or its
    :class:`~cosimshaft.cosim.errors.StepDiscarded`); a step the algorithm itself turns
    down is a rejected :class:`StepOutcome`.

    Attributes
    ----------
    name : str
        The ``experiment.algorithm`` it implements.
    stepping : list of Instance
        The FMUs in the order a sweep calls them (after :meth:`initialize`).
    gauss_seidel : bool
        Each FMU of a sweep sees the outputs of those stepped before it.
    stats : dict
        Run statistics, copied into ``Result.stats``.
    needs_rollback : bool
        Class attribute: rolls FMUs back (canGetAndSetFMUstate, checked by the execution
        before any FMU is instantiated) …
    rollback_optional : bool
        … unless this is set: FMUs without state support are then listed in
        ``execution.without_state`` and handled by the algorithm.
    fixed_grid : bool
        Class attribute: the communication points are ``start + k·step_size`` (else the
        algorithm proposes each step through :meth:`step_size`).
    accepts_discard_retries : bool
        Class attribute: ``discard_retries`` may be given to the execution …
    raises_step_discarded : bool
        … and applies: an fmi2Discard raises ``StepDiscarded``, which the execution
        retries as 2, 4 … substeps.
    """

    name = ""
    needs_rollback = False
    rollback_optional = False
    fixed_grid = True
    accepts_discard_retries = True
    raises_step_discarded = False

    def __init__(self):
        self.execution = None               # the Execution, set by initialize
        self.stepping: list[Instance] = []
        self.gauss_seidel = False
        self.stats: dict = {}

    def initialize(self, execution) -> None:
        """Set up for ``execution`` once its FMUs are wired and initialised (they are in
        step mode, their outputs in ``execution.Y``)."""
        raise NotImplementedError

    def do_step(self, t: float, h: float, t_end: float | None = None) -> StepOutcome:
        """Step every FMU from ``t`` over ``h``.

        Parameters
        ----------
        t, h : float
            Start and size of the step [s].
        t_end : float, optional
            The communication point the step lands on when the execution shortened the
            proposed step to reach it (a record point or the stop time); None: t + h.

        Returns
        -------
        StepOutcome
            Accepted (the outputs in ``execution.Y`` are at the step's end) or rejected
            with a reason (the FMUs and ``Y`` are back at t).
        """
        raise NotImplementedError

    def step_size(self) -> float:
        """The next step the algorithm proposes (an adaptive execution asks before each
        step)."""
        return self.execution.system.experiment.step_size

    def sample(self, t: float) -> tuple[float, np.ndarray]:
        """The time and the outputs to record after a step the execution's clock puts
        at ``t``."""
        return t, self.execution.Y

    def fast_loop(self, execution, result: Result):
        """A compiled runner of the fixed-grid loop (``run(n_steps, rec_every, start, h,
        bar)``), or None for the Python loop."""
        return None

    def finish(self) -> None:
        """After the last step of a run: complete the statistics."""

    def release(self) -> None:
        """Free what the algorithm holds in the FMUs (saved states); before they are freed."""

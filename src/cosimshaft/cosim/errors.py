"""The errors a co-simulation run stops with, and the one place their messages are built.

Every algorithm reports a failed FMU step through :func:`step_failure` and non-finite
outputs through :func:`not_finite` (the compiled fixed-step loop as well), so a failure
reads the same whichever algorithm or loop met it.
"""
from __future__ import annotations

import signal
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .instance import Instance
    from .results import Result


class MasterError(RuntimeError):
    """The run stopped; the message names component, variable and time.

    Parameters
    ----------
    message : str
        What happened, where and when.
    result : Result, optional
        What was recorded up to the failure (set by the execution).
    """

    def __init__(self, message: str, result: Result | None = None):
        super().__init__(message)
        self.result = result


class StepDiscarded(MasterError):
    """An FMU answered fmi2Discard: it rejected the step at this size (its state is the
    step start's); a master may roll back and retry smaller.

    Parameters
    ----------
    message : str
        The message (see :func:`step_failure`).
    component : str
        The FMU that discarded the step.
    time : float
        The step's start time [s].
    """

    def __init__(self, message: str, component: str, time: float):
        super().__init__(message)
        self.component, self.time = component, time


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) or SIGTERM during a run: a KeyboardInterrupt whose message says
    when, ``result`` holds what was recorded up to then (also written to the results
    file) and ``signum`` which signal it was."""

    def __init__(self, message: str, result: Result | None = None, signum: int = signal.SIGINT):
        super().__init__(message)
        self.result = result
        self.signum = int(signum)


def step_failure(inst: Instance, t: float, h: float, exc: Exception, *, discard_hint: str | None = None,
                 show_step: bool = False) -> MasterError:
    """The error for an FMU call of the step from ``t`` that failed.

    Parameters
    ----------
    inst : Instance
        The FMU whose call failed (its log gives the root cause).
    t, h : float
        Start and size of the step [s].
    exc : Exception
        The failed call (an ``FMICallException``; its ``status`` 2 is fmi2Discard).
    discard_hint : str, optional
        Given, an fmi2Discard is a :class:`StepDiscarded` (a step that may be retried
        smaller) whose message ends with this hint; without it a discard is a failure
        like any other.
    show_step : bool
        Name the step size in the failure message.

    Returns
    -------
    MasterError
        ``"<component> failed at t = … s: <the FMU's message>"``, or a
        :class:`StepDiscarded`.
    """
    if discard_hint is not None and getattr(exc, "status", None) == 2:
        return StepDiscarded(f"{inst.name} discarded the step at t = {t:.6g} s (step {h:.3g} s, "
                             f"fmi2Discard): {inst.message()}; {discard_hint}", inst.name, t)
    step = f" (step {h:.3g} s)" if show_step else ""
    return MasterError(f"{inst.name} failed at t = {t:.6g} s{step}: {inst.message()}")


def not_finite(name: str, t: float) -> MasterError:
    """The error for an output ``name`` that is NaN or infinite after the step to ``t``."""
    return MasterError(f"{name} is not finite at t = {t:.6g} s")

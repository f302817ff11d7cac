"""Monolithic reference: the co-simulated system as ONE ODE in one process.

Not co-simulation: the model the co-simulation is checked against. For systems of the
standard topology — MotorDrive (prescribed | induction | vfd), GasForce (indicator |
table), CrankTrain and 0 or 4 OilFilmBearing, wired as in the embedded scenarios — the
same equations are integrated together, built from the physics functions and the FMUs'
own model functions (no formula of its own): the crank train's CasADi right-hand side,
outputs and RK4-with-impact-update step, the gas cycle, the motor drive and the bearing
FMU's film function, evaluated at every integrator stage. Integrator: classical RK4 with
a fixed step, code-generated to C by CasADi and compiled once.

Modules, one concern each:

* :mod:`.topology` — which systems (:func:`topology`: the components by role);
* :mod:`.parameters` — the scenario's parameters as the FMUs read them;
* :mod:`.definitions` — the FMU definitions shared with the FMUs (the bearing model,
  every FMU's output units);
* :mod:`.components` — the gas force and the motor drive in CasADi, from physics;
* :mod:`.model` — :class:`MonolithicModel`: the CasADi graph, initial state, stability
  bound, default step;
* :mod:`.compiled` — the compiled C library (and the CasADi VM fallback);
* :mod:`.run` — :func:`run_monolithic`, :func:`consistent_start`.

The result carries the co-simulation's column names (``crank.T_motor_end``,
``crank.omegaj_1``, ``motor.omega``, ``gas.F_gas_1``, ``bearing1.Fx`` …) so
:func:`cosimshaft.analysis.summary.summarize` and the plots work on it unchanged.

Imports physics, fmubuild and cosim's system and results; cosim and physics never
import it.
"""
from __future__ import annotations

# ruff: noqa: F401 -- this module's purpose is the re-export
from ..cosim.system import ScenarioError
from .compiled import CompiledModel
from .components import (
    GAS_OUTPUTS,
    MOTOR_OUTPUTS,
    N_GAS,
    N_MOTOR,
    indicator_sx,
    indicator_vector,
    motor_sx,
    motor_vector,
    table_sx,
)
from .definitions import bearing_model
from .model import MAX_STEP, STABILITY, MonolithicModel
from .parameters import bearing_parameters, crank_params, gas_cylinders, motor_params
from .run import consistent_start, run_monolithic
from .topology import KINDS, Topology  # not topology(): the module keeps its name

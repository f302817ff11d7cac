"""Clearance and operating-point sweeps, in three parts re-exported here:

* :mod:`cosimshaft.cosim.sweep_plan` — the plan: the axes, the mapping of each axis onto
  FMU parameters and the grid of cases, checked before any run (:func:`plan`);
* :mod:`cosimshaft.cosim.sweep_run` — the execution and its case store: one case's run,
  :func:`run_sweep` in this process or on a dask.distributed cluster, and the
  :class:`CaseStore` a rerun resumes from;
* :mod:`cosimshaft.analysis.sweep_ranking` — the ranking by the paper's criteria (§6.2)
  and the tables.
"""
from cosimshaft.analysis.sweep_ranking import (CRITERIA, RANK_METHODS, RankError, Ranking,
                                               format_ranking, markdown_table, rank, table_rows,
                                               write_tables)

from .sweep_plan import (N_CYL, NAMED_AXES, Axis, Case, SweepError, axis_overrides, case_key,
                         parse_set, parse_values, plan)
from .sweep_run import CaseStore, SweepResult, local_client, run_case, run_sweep

__all__ = [
    # plan
    "NAMED_AXES", "N_CYL", "SweepError", "Axis", "Case", "parse_values", "parse_set",
    "axis_overrides", "case_key", "plan",
    # execution and case store
    "run_case", "CaseStore", "SweepResult", "run_sweep", "local_client",
    # ranking and tables
    "CRITERIA", "RANK_METHODS", "RankError", "Ranking", "rank", "table_rows", "write_tables",
    "markdown_table", "format_ranking",
]

"""The ranking of a sweep's configurations by the paper's criteria (§6.2, Fig. 22) and its
tables: table.csv / table.md of every case, and the ranking best first.

Works on finished sweeps as :mod:`cosimshaft.cosim.sweep_run` returns them (a result with
``axes``, ``cases`` and ``records``; each record a mapping with ``status`` and
``metrics``), without importing the co-simulation.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

#: the paper's ranking criteria (§6.2, Fig. 22), all "lower is better":
#: (metric key of case_metrics, label, unit, scale from SI to the unit shown)
CRITERIA = (
    ("peak_stress", "peak stress", "MPa", 1e-6),
    ("angular_amplitude", "max angular displacement", "deg", 180.0 / math.pi),
    ("max_rub", "max rub", "um", 1e6),
    ("resonance_count", "resonance points", "", 1.0),
)
RANK_METHODS = ("rank-sum", "lexicographic")


class RankError(ValueError):
    """An unknown ranking method."""


# ---- ranking -------------------------------------------------------------------------------
@dataclass
class Ranking:
    """Configurations best first. ``order``: indices into the records; ``score``: the rank
    sum (rank-sum) or None (lexicographic); ``criteria``: the metric keys used;
    ``dropped``: criteria no case has a value for."""
    method: str
    order: list[int]
    score: dict[int, float]
    ranks: dict[int, dict[str, float]]
    criteria: list[str]
    dropped: list[str]
    failed: list[int]

    def explain(self) -> str:
        """How the criteria combine, in one sentence (what was left out, how many failed)."""
        crit = ", ".join(next(l for k, l, _, _ in CRITERIA if k == c) for c in self.criteria)
        text = {"rank-sum": (f"rank sum: each configuration is ranked 1 (best, lowest) … n on each "
                             f"criterion ({crit}; ties share their mean rank); the ranks are added "
                             f"with equal weight, lowest sum first; equal sums are ordered by the "
                             f"criteria in that order"),
                "lexicographic": (f"lexicographic: ordered by {crit}, each criterion deciding only "
                                  f"between configurations equal in all those before it")}[self.method]
        if self.dropped:
            text += f"; left out (no value in any case): {', '.join(self.dropped)}"
        if self.failed:
            text += f"; {len(self.failed)} failed case(s) unranked"
        return text


def rank(records: list[dict], method: str = "rank-sum",
         criteria: Iterable[str] = tuple(k for k, *_ in CRITERIA)) -> Ranking:
    """Rank the finished cases, every criterion lower-is-better (paper §6.2: lower peak
    stress, angular displacement, rub and fewer resonance points are better).

    Parameters
    ----------
    records : list of dict
        Case records (``status``, ``metrics``), e.g. ``SweepResult.records``.
    method : str, optional
        ``"rank-sum"`` (ranks 1…n per criterion, ties at their mean rank, added; equal
        sums ordered lexicographically) or ``"lexicographic"``.
    criteria : iterable of str, optional
        Metric keys, in order of precedence; default every key of :data:`CRITERIA`.

    Returns
    -------
    Ranking
        The ok cases best first; failed cases listed apart. A case missing one criterion
        ranks last on it; a criterion no case has is dropped.

    Raises
    ------
    RankError
        ``method`` is not one of :data:`RANK_METHODS`.
    """
    if method not in RANK_METHODS:
        raise RankError(f"rank method {method!r}; allowed: {', '.join(RANK_METHODS)}")
    ok = [i for i, r in enumerate(records) if r["status"] == "ok"]
    failed = [i for i, r in enumerate(records) if r["status"] != "ok"]
    crit, dropped = [], []
    for c in criteria:
        (crit if any(_num(records[i]["metrics"].get(c)) is not None for i in ok) else dropped).append(c)

    def value(i, c):
        v = _num(records[i]["metrics"].get(c))
        return math.inf if v is None else v

    ranks = {i: {} for i in ok}
    for c in crit:
        vals = sorted(value(i, c) for i in ok)
        for i in ok:
            v = value(i, c)
            lo = vals.index(v)
            hi = len(vals) - 1 - vals[::-1].index(v)
            ranks[i][c] = 1 + 0.5 * (lo + hi)      # mean rank of the tie
    lex = {i: tuple(value(i, c) for c in crit) for i in ok}
    if method == "rank-sum":
        score = {i: float(sum(ranks[i].values())) for i in ok}
        order = sorted(ok, key=lambda i: (score[i], lex[i], i))
    else:
        score = {}
        order = sorted(ok, key=lambda i: (lex[i], i))
    return Ranking(method, order, score, ranks, crit, dropped, failed)


def _num(v) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


# ---- tables --------------------------------------------------------------------------------
def table_rows(result, ranking: Ranking) -> tuple[list[str], list[list[str]]]:
    """Every case as a table row.

    Parameters
    ----------
    result : SweepResult
        The finished sweep (``axes``, ``cases``, ``records``).
    ranking : Ranking
        Its ranking (:func:`rank`).

    Returns
    -------
    header : list of str
        Axis labels, status, rank, rank sum (rank-sum only), the scalar metrics, error, case.
    rows : list of list of str
        One per case, grid order.
    """
    keys: list[str] = []
    for r in result.records:
        for k in r.get("metrics", {}):
            if k not in keys and not isinstance(r["metrics"][k], (dict, list)):
                keys.append(k)
    position = {i: n + 1 for n, i in enumerate(ranking.order)}
    header = ([a.label for a in result.axes] + ["status", "rank"]
              + (["rank sum"] if ranking.method == "rank-sum" else []) + keys + ["error", "case"])
    rows = []
    for i, (c, r) in enumerate(zip(result.cases, result.records)):
        row = [f"{c.params[a.name]:g}" for a in result.axes] + [r["status"], str(position.get(i, ""))]
        if ranking.method == "rank-sum":
            row.append(f"{ranking.score[i]:g}" if i in ranking.score else "")
        for k in keys:
            v = r.get("metrics", {}).get(k)
            row.append("" if v is None else (f"{v:.6g}" if isinstance(v, (int, float)) else str(v)))
        row += [r.get("error", ""), c.key]
        rows.append(row)
    return header, rows


def write_tables(result, ranking: Ranking, out: Path) -> tuple[Path, Path]:
    """Write ``out/table.csv`` (:func:`table_rows`) and ``out/table.md`` (the same table,
    then the ranking of :func:`format_ranking`).

    Parameters
    ----------
    result : SweepResult
        The finished sweep.
    ranking : Ranking
        Its ranking.
    out : Path
        Folder, created if missing.

    Returns
    -------
    tuple of Path
        The CSV and the Markdown file.
    """
    out.mkdir(parents=True, exist_ok=True)
    header, rows = table_rows(result, ranking)
    csv_path = out / "table.csv"
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    md_path = out / "table.md"
    md_path.write_text(markdown_table(header, rows) + "\n\n## Ranking\n\n" + format_ranking(result, ranking)
                       + "\n")
    return csv_path, md_path


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown pipe table (``|`` in a cell escaped).

    Parameters
    ----------
    header : list of str
        Column titles.
    rows : list of list of str
        The cells, one list per row.

    Returns
    -------
    str
        The table, no trailing newline.
    """
    esc = lambda s: str(s).replace("|", "\\|")
    lines = ["| " + " | ".join(map(esc, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(esc, r)) + " |" for r in rows]
    return "\n".join(lines)


def format_ranking(result, ranking: Ranking) -> str:
    """The ranking, best first, with the criteria in display units and how they combine.

    Parameters
    ----------
    result : SweepResult
        The finished sweep.
    ranking : Ranking
        Its ranking.

    Returns
    -------
    str
        A sentence (:meth:`Ranking.explain`), a blank line, then a Markdown table: the
        ranked cases, then the failed ones.
    """
    lines = [f"Combined by {ranking.explain()}.", ""]
    shown = [(k, l, u, s) for k, l, u, s in CRITERIA if k in ranking.criteria]
    header = ["#"] + [a.label for a in result.axes] + [f"{l} [{u}]" if u else l for _, l, u, _ in shown]
    if ranking.method == "rank-sum":
        header.append("rank sum")
    rows = []
    for n, i in enumerate(ranking.order, start=1):
        c, r = result.cases[i], result.records[i]
        row = [str(n)] + [f"{c.params[a.name]:g}" for a in result.axes]
        for k, _, _, s in shown:
            v = _num(r["metrics"].get(k))
            row.append("—" if v is None else f"{v * s:.4g}")
        if ranking.method == "rank-sum":
            row.append(f"{ranking.score[i]:g}")
        rows.append(row)
    for i in ranking.failed:
        c, r = result.cases[i], result.records[i]
        rows.append(["—"] + [f"{c.params[a.name]:g}" for a in result.axes] + ["failed"]
                    + [""] * (len(header) - len(result.axes) - 2))
    return "\n".join(lines) + markdown_table(header, rows)

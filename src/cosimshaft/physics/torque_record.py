"""Measured torque records: reading, interpolation, time offset and end behaviour.

Record file format (CSV, UTF-8)
-------------------------------
::

    # torque at the motor-shaft/coupling strain-gauge section, test 2026-05-12
    time [s], T_meas [N.m], omega_meas [rpm]
    0.0000, 1520.3, 1486.1
    0.0005, 1611.8, 1486.0
    ...

* Lines whose first non-blank character is ``#`` are comments; blank lines are skipped.
* The first other line is the header: comma-separated column names, each optionally
  followed by its unit in square brackets. Columns may come in any order; columns
  other than the ones below are read (they must be numeric) and ignored.

  ============== ========== ============================== ==================
  column         required   meaning                        units (default 1st)
  ============== ========== ============================== ==================
  ``time``       yes        sample time, strictly rising   ``s``, ``ms``
  ``T_meas``     yes        measured shaft torque          ``N.m``, ``kN.m``
  ``omega_meas`` no         measured shaft speed           ``rad/s``, ``rpm``
  ============== ========== ============================== ==================

  Unit spellings ``N·m``, ``Nm``, ``N*m`` (and the same with ``kN``) and ``r/min``,
  ``1/min`` are accepted as aliases.
* Every data row has exactly as many cells as the header, each a finite number; an
  empty cell or ``NA`` / ``N/A`` / ``null`` / ``none`` is a missing value (an error,
  named as such), ``nan`` / ``inf`` are not finite (an error).
* At least two data rows.
* The comment lines are kept (:attr:`TorqueRecord.comments`): a record produced by a
  model says so there (e.g. the shipped synthetic sample).

A file breaking any rule raises :class:`ValueError` whose message starts with the
file name and the (1-based) line number, e.g. ``rec.csv, line 7: time 0.25 s is not
greater than the previous 0.25 s``.

Evaluation
----------
A sample taken at record time ``tau`` plays at simulation time ``tau + time_offset``.
Interpolation between samples is ``linear``, ``cubic`` (scipy ``CubicSpline``,
not-a-knot ends) or ``hold`` (zero-order hold: the last sample at or before the time).
Outside the record span ``[t_first, t_last]`` the ``end`` behaviour decides:

* ``hold``   -- the first / last value is held;
* ``repeat`` -- the record is wrapped periodically with period ``t_last - t_first``
  (the last sample's time maps onto the first sample: include a closing sample
  equal to the first one for a seamless loop);
* ``error``  -- :class:`RecordRangeError` naming the time and the record span.

Binary form
-----------
:meth:`TorqueRecord.save_npz` writes a record (or the rows of it a replay plays,
:meth:`TorqueRecord.rows_covering`) as an uncompressed ``.npz`` holding the arrays
``time`` [s], ``T_meas`` [N·m], optionally ``omega_meas`` [rad/s] (already SI, 8 bytes a
sample) and ``source`` (the file it was read from, for messages);
:meth:`TorqueRecord.from_npz` reads it back without parsing text, and
:meth:`TorqueRecord.from_file` takes either form by the file name's suffix. ``cosimshaft
validate`` hands the TorqueReplay FMU its record this way, so the CSV is parsed once.

:func:`read_csv_columns` is the generic reader behind this format; the gas-pressure
table of :mod:`cosimshaft.physics.gas_force` uses it too.
"""
from __future__ import annotations

import math
import re
import zipfile
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy.interpolate import CubicSpline

INTERPOLATIONS = ("linear", "cubic", "hold")
END_BEHAVIOURS = ("hold", "repeat", "error")

#: allowed units per column (first = SI default) with the factor converting to SI
RECORD_UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3},
    "T_meas": {"N.m": 1.0, "kN.m": 1e3, "N·m": 1.0, "Nm": 1.0, "N*m": 1.0,
               "kN·m": 1e3, "kNm": 1e3, "kN*m": 1e3},
    "omega_meas": {"rad/s": 1.0, "rpm": 2.0 * math.pi / 60.0, "r/min": 2.0 * math.pi / 60.0,
                   "1/min": 2.0 * math.pi / 60.0},
}
#: cells read as a missing value (compared lower-case)
MISSING_TOKENS = ("", "na", "n/a", "null", "none", "-")
#: file-name suffix of the binary form (:meth:`TorqueRecord.save_npz`)
NPZ_SUFFIX = ".npz"
#: samples kept beyond either end of a span by :meth:`TorqueRecord.rows_covering`. Where a
#: cubic (not-a-knot) spline's rows start, its end condition reaches into it shrinking by a
#: factor of at least 2 a sample (1 / (2 - √3) ≈ 3.7 evenly sampled), so over the span the
#: spline of the kept rows is the whole record's. Measured: on the shipped sample (0.4 s
#: span) and 300 000 rows (0.3 s) up to 1.7e-12 of the range apart with 16 samples of
#: margin, bit-identical from 32 on; on 200 random records sampled unevenly (up to 10:1)
#: 2 apart with 32, none with 64 or more.
SPAN_MARGIN = 256
#: arrays of the binary form: (name, required)
_NPZ_ARRAYS = (("time", True), ("T_meas", True), ("omega_meas", False))
#: the first bytes of a zip archive (an .npz), with members and empty
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")

_HEADER_CELL = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[\s*([^\]]*?)\s*\])?$")


class RecordRangeError(ValueError):
    """A record was evaluated outside its time span with ``end="error"``."""


@dataclass(frozen=True)
class CsvColumns:
    """Numeric columns read by :func:`read_csv_columns` (already converted to SI)."""

    path: str
    header_line: int
    names: tuple[str, ...]
    units: dict[str, str]
    data: dict[str, np.ndarray]
    lines: np.ndarray  # 1-based file line number of each data row
    comments: tuple[str, ...] = ()  # comment lines, without the leading '#'

    def line_error(self, row: int, message: str) -> ValueError:
        return ValueError(f"{self.path}, line {int(self.lines[row])}: {message}")


def read_csv_columns(path, units: Mapping[str, Mapping[str, float]] | None = None,
                     required: Sequence[str] = (), what: str = "table",
                     default_units: Mapping[str, Mapping[str, float]] | None = None) -> CsvColumns:
    """Read a comma-separated numeric table with a named header (format above).

    ``units`` maps a column name to its allowed units (first = default when the header
    gives none) and their factors to SI; ``default_units`` does the same for columns
    matched by name pattern (key: a regular expression). Columns known to neither are
    read unconverted. ``required`` columns must be present. Every problem raises
    ``ValueError("<path>, line <n>: ...")``.
    """
    units = dict(units or {})
    default_units = dict(default_units or {})
    name = str(path)
    try:
        fh = open(path, encoding="utf-8-sig", newline=None)
    except OSError as exc:
        raise ValueError(f"{name}: cannot read {what} file ({exc.strerror or exc})") from exc
    with fh:
        try:
            return _read_csv_lines(fh, name, units, required, default_units)
        except UnicodeDecodeError as exc:
            raise ValueError(f"{name}: {what} file is not UTF-8 text ({exc.reason})") from exc


def _read_csv_lines(fh, name: str, units, required, default_units) -> CsvColumns:
    """The parse of :func:`read_csv_columns`, line by line from an open file: the values
    go into one typed array per column, the line numbers into one more (8 bytes a number
    each, handed to numpy without a copy; measured before with the whole text and a list
    per row: ≈ 400 B a row, 968 MB for 2 million rows)."""

    header_line = 0
    names: list[str] = []
    col_units: dict[str, str] = {}
    factors: list[float] = []
    columns: list[array] = []          # one typed array per column: no copy at the end
    lines = array("q")
    comments: list[str] = []
    last_line = 0
    for lineno, raw in enumerate(fh, start=1):
        last_line = lineno
        line = raw.strip()
        if line.startswith("#"):
            comments.append(line[1:].strip())
            continue
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        if not header_line:
            header_line = lineno
            names, col_units, factors = _parse_header(cells, name, lineno, units, required, default_units)
            continue
        if not columns:
            columns = [array("d") for _ in names]
        _append_row(cells, name, lineno, names, factors, columns)
        lines.append(lineno)
    if not header_line:
        raise ValueError(f"{name}, line {last_line}: no header line (file has no data)")
    columns = columns or [array("d") for _ in names]
    return CsvColumns(path=name, header_line=header_line, names=tuple(names), units=col_units,
                      data={n: np.frombuffer(c, dtype=float) for n, c in zip(names, columns)},
                      lines=np.frombuffer(lines, dtype=np.int64), comments=tuple(comments))


def _parse_header(cells: list[str], name: str, lineno: int, units, required,
                  default_units) -> tuple[list[str], dict[str, str], list[float]]:
    """The header (line ``lineno`` of file ``name``, split into ``cells``): the column
    names, the unit of each column as given (or its default) and its factor to SI.
    ValueError for a cell that is no name [unit], a name given twice, a unit not allowed
    or a required column missing."""
    names: list[str] = []
    col_units: dict[str, str] = {}
    factors: list[float] = []
    for cell in cells:
        m = _HEADER_CELL.match(cell)
        if m is None:
            raise ValueError(f"{name}, line {lineno}: header cell {cell!r} is not "
                             "a column name (optionally followed by [unit])")
        cname, unit = m.group(1), m.group(2)
        if cname in col_units:
            raise ValueError(f"{name}, line {lineno}: column {cname!r} appears twice")
        col_units[cname], factor = _column_unit(cname, unit, name, lineno, units, default_units)
        factors.append(factor)
        names.append(cname)
    missing = [r for r in required if r not in col_units]
    if missing:
        # a column differing only in case is the usual slip: name it
        hints = [f"{c!r} for {r!r}" for r in missing for c in names
                 if c.lower() == r.lower()]
        hint = f"; names are case-sensitive: {', '.join(hints)}" if hints else ""
        raise ValueError(f"{name}, line {lineno}: header lacks the required column(s) "
                         f"{', '.join(missing)} (found {', '.join(names)}){hint}")
    return names, col_units, factors


def _column_unit(cname: str, unit: str | None, name: str, lineno: int, units,
                 default_units) -> tuple[str, float]:
    """The unit of column ``cname`` (``unit`` as the header gave it, None for none) and
    its factor to SI: from ``units`` by name, else from the first pattern of
    ``default_units`` the name matches, else as given with factor 1."""
    allowed = units.get(cname)
    if allowed is None:
        for pattern, table in default_units.items():
            if re.fullmatch(pattern, cname):
                allowed = table
                break
    if allowed is None:
        return unit or "", 1.0
    if not unit:
        unit = next(iter(allowed))
    if unit not in allowed:
        raise ValueError(f"{name}, line {lineno}: unit [{unit}] of column {cname!r} "
                         f"is not one of {', '.join(allowed)}")
    return unit, float(allowed[unit])


def _append_row(cells: list[str], name: str, lineno: int, names: list[str], factors: list[float],
                columns: list[array]) -> None:
    """Append data row ``cells`` (line ``lineno``), converted to SI, to ``columns``;
    ValueError for a wrong number of cells or a missing, non-numeric or infinite value."""
    if len(cells) < len(names):
        raise ValueError(f"{name}, line {lineno}: too few columns ({len(cells)}; "
                         f"the header has {len(names)})")
    if len(cells) > len(names):
        raise ValueError(f"{name}, line {lineno}: too many columns ({len(cells)}; "
                         f"the header has {len(names)})")
    for cname, cell, factor, column in zip(names, cells, factors, columns):
        if cell.lower() in MISSING_TOKENS:
            raise ValueError(f"{name}, line {lineno}: missing value "
                             f"{'(empty cell)' if not cell else repr(cell)} in column {cname!r}")
        try:
            v = float(cell)
        except ValueError:
            raise ValueError(f"{name}, line {lineno}: non-numeric cell {cell!r} in column "
                             f"{cname!r}") from None
        if not math.isfinite(v):
            raise ValueError(f"{name}, line {lineno}: cell {cell!r} in column {cname!r} "
                             "is not finite")
        column.append(v * factor)


def _step_scan(t: np.ndarray, chunk: int = 1 << 16) -> tuple[int, float]:
    """Scan the sample times ``t`` [s] for the first one not greater than the one before.

    Parameters
    ----------
    t : ndarray
        Sample times [s], at least 2.
    chunk : int
        Intervals differenced at a time: the scan's scratch memory is ``chunk`` numbers,
        not a copy of the column.

    Returns
    -------
    (int, float)
        The index of the first sample not greater than the previous (-1 when they all
        rise; a NaN counts as not greater) and the smallest interval [s] (exactly
        ``min(diff(t))``).
    """
    step_min = math.inf
    for i in range(0, t.size - 1, chunk):
        d = np.diff(t[i:i + chunk + 1])
        rising = d > 0
        if not rising.all():
            return i + 1 + int(np.argmin(rising)), float(np.min(d))
        step_min = min(step_min, float(d.min()))
    return -1, step_min


def _load_npz(name: str) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` file ``name`` (no pickled objects); ValueError naming
    the file when it cannot be read."""
    try:
        with open(name, "rb") as fh:
            if fh.read(4) not in _ZIP_MAGIC:
                raise ValueError("not an .npz archive")
        with np.load(name, allow_pickle=False) as z:
            return {key: z[key] for key in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ValueError(f"{name}: cannot read torque record file ({reason})") from None


def _check_npz_array(name: str, key: str, values: np.ndarray) -> None:
    """A binary-form column: 1-D, real numbers, all finite; ValueError naming the array
    and the first bad sample (0-based)."""
    if values.ndim != 1 or values.dtype.kind not in "fiu":
        raise ValueError(f"{name}: array {key!r} is not a 1-D array of numbers "
                         f"(shape {values.shape}, dtype {values.dtype})")
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise ValueError(f"{name}: array {key!r}, sample {int(bad[0])}: "
                         f"{float(values[bad[0]])!r} is not finite")


@dataclass(frozen=True)
class RecordSummary:
    """What :meth:`TorqueRecord.summary` keeps of a record: its numbers and labels without
    its columns (a few hundred bytes whatever its length)."""

    source: str
    header_line: int                 # 1-based line of the CSV header (0: not from a CSV)
    units: dict[str, str]            # unit per column as the file gave it
    comments: tuple[str, ...]
    samples: int
    t_first: float                   # s
    t_last: float                    # s
    interval_median: float           # s, the median sample interval
    T_mean: float                    # N·m
    omega_mean: float | None         # rad/s; None without an omega_meas column

    @property
    def duration(self) -> float:
        """``t_last - t_first`` [s]."""
        return self.t_last - self.t_first

    @property
    def has_omega(self) -> bool:
        return self.omega_mean is not None


class TorqueRecord:
    """A measured torque (and optionally speed) record, evaluable at any time.

    ``time`` strictly increasing [s], ``T_meas`` [N·m], ``omega_meas`` [rad/s] or None.
    See the module docstring for ``interpolation``, ``end`` and ``time_offset``.
    """

    def __init__(self, time, T_meas, omega_meas=None, *, interpolation: str = "linear",
                 end: str = "hold", time_offset: float = 0.0, source: str = "<array>"):
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation {interpolation!r} is not one of "
                             f"{' | '.join(INTERPOLATIONS)}")
        if end not in END_BEHAVIOURS:
            raise ValueError(f"end {end!r} is not one of {' | '.join(END_BEHAVIOURS)}")
        if not math.isfinite(time_offset):
            raise ValueError(f"time_offset {time_offset!r} is not finite")
        t = np.asarray(time, dtype=float)
        T = np.asarray(T_meas, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"{source}: a torque record needs at least 2 samples")
        if T.shape != t.shape:
            raise ValueError(f"{source}: T_meas has {T.size} samples, time has {t.size}")
        not_rising, step_min = _step_scan(t)
        if not_rising >= 0:
            raise ValueError(f"{source}: time is not strictly increasing")
        self.source = source
        self.time = t
        self.T_meas = T
        self.omega_meas = None if omega_meas is None else np.asarray(omega_meas, dtype=float)
        if self.omega_meas is not None and self.omega_meas.shape != t.shape:
            raise ValueError(f"{source}: omega_meas has {self.omega_meas.size} samples, "
                             f"time has {t.size}")
        self.interpolation = interpolation
        self.end = end
        self.time_offset = float(time_offset)
        #: set by :meth:`from_csv`: comment lines, header line number, unit per column
        self.comments: tuple[str, ...] = ()
        self.header_line = 0
        self.units: dict[str, str] = {}
        self.lines: np.ndarray | None = None
        # tolerance for "at a sample" / "at the end" against round-off of t - offset
        self._tol = 1e-9 * step_min
        self._splines = None
        if interpolation == "cubic":
            ys = [T] if self.omega_meas is None else [T, self.omega_meas]
            self._splines = [CubicSpline(t, y, bc_type="not-a-knot") for y in ys]

    # ---- construction from a file ------------------------------------------------------
    @classmethod
    def from_csv(cls, path, *, interpolation: str = "linear", end: str = "hold",
                 time_offset: float = 0.0) -> "TorqueRecord":
        """Read a record file (format in the module docstring)."""
        cols = read_csv_columns(path, RECORD_UNITS, required=("time", "T_meas"),
                                what="torque record")
        n = cols.lines.size
        if n < 2:
            where = cols.lines[-1] if n else cols.header_line
            raise ValueError(f"{cols.path}, line {int(where)}: {n} data row(s); a torque record "
                             "needs at least 2")
        t = cols.data["time"]
        k = _step_scan(t)[0]
        if k >= 0:
            raise cols.line_error(k, f"time {t[k]:.9g} s is not greater than the previous "
                                     f"{t[k - 1]:.9g} s")
        rec = cls(t, cols.data["T_meas"], cols.data.get("omega_meas"),
                  interpolation=interpolation, end=end, time_offset=time_offset,
                  source=cols.path)
        rec.comments = cols.comments
        rec.header_line = cols.header_line
        rec.units = dict(cols.units)
        rec.lines = cols.lines
        return rec

    @classmethod
    def from_npz(cls, path, *, interpolation: str = "linear", end: str = "hold",
                 time_offset: float = 0.0) -> "TorqueRecord":
        """Read a record in its binary form (module docstring), as :meth:`save_npz` writes it.

        Parameters
        ----------
        path : str or Path
            The ``.npz`` file.
        interpolation, end : str
            As for :class:`TorqueRecord`.
        time_offset : float
            [s], as for :class:`TorqueRecord`.

        Returns
        -------
        TorqueRecord
            Its :attr:`source` is the file the arrays were first read from.

        Raises
        ------
        ValueError
            Naming the file: unreadable, an array missing, not 1-D numbers, not finite,
            or a record the constructor refuses.
        """
        name = str(path)
        arrays = _load_npz(name)
        for key, required in _NPZ_ARRAYS:
            if key in arrays:
                _check_npz_array(name, key, arrays[key])
            elif required:
                raise ValueError(f"{name}: torque record file lacks the array {key!r} "
                                 f"(has {', '.join(sorted(arrays)) or 'none'})")
        source = arrays.get("source")
        source = str(source) if source is not None and source.dtype.kind == "U" else name
        return cls(arrays["time"], arrays["T_meas"], arrays.get("omega_meas"),
                   interpolation=interpolation, end=end, time_offset=time_offset, source=source)

    @classmethod
    def from_file(cls, path, **options) -> "TorqueRecord":
        """Read a record file in either form.

        Parameters
        ----------
        path : str or Path
            :meth:`from_npz` reads it when its name ends in ``.npz``, else :meth:`from_csv`.
        **options
            ``interpolation``, ``end``, ``time_offset`` (as for :class:`TorqueRecord`).
        """
        if str(path).lower().endswith(NPZ_SUFFIX):
            return cls.from_npz(path, **options)
        return cls.from_csv(path, **options)

    def summary(self) -> RecordSummary:
        """The record's numbers without its columns (:class:`RecordSummary`): the means
        and the median interval as numpy computes them on the columns, so a caller that
        drops the record afterwards gets the same values. Scratch memory: one interval
        per sample (8 B a row), sorted in place."""
        interval = float(np.median(np.diff(self.time), overwrite_input=True))
        omega = None if self.omega_meas is None else float(np.mean(self.omega_meas))
        return RecordSummary(source=self.source, header_line=self.header_line,
                             units=dict(self.units), comments=self.comments,
                             samples=int(self.time.size), t_first=self.t_first,
                             t_last=self.t_last, interval_median=interval,
                             T_mean=float(np.mean(self.T_meas)), omega_mean=omega)

    # ---- the binary form ---------------------------------------------------------------
    def rows_covering(self, tau0: float, tau1: float, margin: int = SPAN_MARGIN) -> slice:
        """The rows an evaluation over record times ``tau0`` … ``tau1`` [s] reads, with
        ``margin`` samples more beyond either end.

        Parameters
        ----------
        tau0, tau1 : float
            Record times [s] (simulation time minus ``time_offset``), ``tau0 <= tau1``.
        margin : int
            Samples kept beyond the samples bracketing the span (:data:`SPAN_MARGIN`).

        Returns
        -------
        slice
            Rows of :attr:`time`; a record built from them (any interpolation, end
            ``hold`` or ``error``) evaluates as this one over the span: bit-identical
            for cubic with the default margin (measured, :data:`SPAN_MARGIN`) and for
            linear; for ``hold`` up to the "at a sample" tolerance (1e-9 of the shortest
            interval, then taken over the rows instead of the whole record).
        """
        lo = int(np.searchsorted(self.time, tau0, side="right")) - 1 - int(margin)
        hi = int(np.searchsorted(self.time, tau1, side="left")) + 1 + int(margin)
        return slice(max(lo, 0), min(hi, self.time.size))

    def save_npz(self, path, rows: slice = slice(None)) -> Path:
        """Write ``rows`` of the record in its binary form (module docstring).

        Parameters
        ----------
        path : str or Path
            The file to write; its name must end in ``.npz``.
        rows : slice
            The rows written (default all), e.g. from :meth:`rows_covering`.

        Returns
        -------
        Path
            ``path``. Written uncompressed from views of the arrays: 8 bytes a sample and
            column (24 B a row with ``omega_meas``).
        """
        path = Path(path)
        if path.suffix.lower() != NPZ_SUFFIX:
            raise ValueError(f"{path}: the binary form of a torque record is a {NPZ_SUFFIX} file")
        arrays = {"time": self.time[rows], "T_meas": self.T_meas[rows],
                  "source": np.array(self.source)}
        if self.omega_meas is not None:
            arrays["omega_meas"] = self.omega_meas[rows]
        np.savez(path, **arrays)
        return path

    # ---- properties -------------------------------------------------------------------
    @property
    def t_first(self) -> float:
        return float(self.time[0])

    @property
    def t_last(self) -> float:
        return float(self.time[-1])

    @property
    def duration(self) -> float:
        return self.t_last - self.t_first

    @property
    def has_omega(self) -> bool:
        return self.omega_meas is not None

    # ---- evaluation -------------------------------------------------------------------
    def record_time(self, t):
        """Record time corresponding to simulation time ``t`` (offset and end applied)."""
        tau = np.asarray(t, dtype=float) - self.time_offset
        t0, t1 = self.t_first, self.t_last
        if self.end == "repeat":
            return t0 + np.mod(tau - t0, t1 - t0)
        if self.end == "error":
            outside = (tau < t0 - self._tol) | (tau > t1 + self._tol)
            if np.any(outside):
                tt = np.broadcast_to(np.asarray(t, dtype=float), tau.shape)
                bad = float(np.atleast_1d(tt)[np.atleast_1d(outside)][0])
                rt = bad - self.time_offset
                side = "past the end" if rt > t1 else "before the start"
                raise RecordRangeError(
                    f"time {bad:.9g} s (record time {rt:.9g} s) is {side} of the torque record "
                    f"{self.source}: it spans {t0:.9g} .. {t1:.9g} s "
                    f"(length {t1 - t0:.9g} s, {self.time.size} samples, time_offset "
                    f"{self.time_offset:.9g} s)")
        return np.clip(tau, t0, t1)

    def _eval(self, k: int, y: np.ndarray, tau):
        if self.interpolation == "linear":
            return np.interp(tau, self.time, y)
        if self.interpolation == "cubic":
            return self._splines[k](tau)
        idx = np.searchsorted(self.time, tau + self._tol, side="right") - 1
        return y[np.clip(idx, 0, y.size - 1)]

    def torque(self, t):
        """Measured torque [N·m] at simulation time(s) ``t``."""
        return self._as_input_shape(t, self._eval(0, self.T_meas, self.record_time(t)))

    def omega(self, t):
        """Measured speed [rad/s] at ``t``; zeros when the record has no omega column."""
        tau = self.record_time(t)
        if self.omega_meas is None:
            return self._as_input_shape(t, np.zeros_like(tau))
        return self._as_input_shape(t, self._eval(1, self.omega_meas, tau))

    def __call__(self, t):
        """``(T_meas, omega_meas)`` at ``t`` (omega zeros when absent)."""
        return self.torque(t), self.omega(t)

    @staticmethod
    def _as_input_shape(t, v):
        v = np.asarray(v, dtype=float)
        return float(v) if np.ndim(t) == 0 else v

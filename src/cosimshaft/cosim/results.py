"""Simulation results: a time series table with units, CSV I/O and quick plots."""
from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np


class Result:
    """Recorded outputs of a run. ``result["crank.T_motor_end"]`` is a numpy array.

    ``name in result`` says whether an output was recorded; ``result[name]`` is its
    column, shape (n,) (KeyError naming the recorded outputs when it was not).

    Parameters
    ----------
    name : str
        Name of the run (the system's name; the file stem for :meth:`from_csv`).
    names : list of str
        The recorded outputs, ``component.variable``.
    units : list of str
        Unit of each output ("" when it has none), same length as ``names``.
    capacity : int
        Rows allocated up front (at least 1); the record doubles when full.

    Attributes
    ----------
    name : str
        Name of the run.
    names, units : list of str
        The outputs and their units.
    n : int
        Rows recorded so far.
    time : ndarray, shape (n,)
        Communication points recorded [s].
    data : ndarray, shape (n, len(names))
        The recorded values, one column per output, in the outputs' units.
    macro_steps : int
        Macro steps taken by the run (0 until an execution sets it).
    wall_time_s : float
        Wall time of the run [s].
    fmu_seconds : dict of str to float
        Time spent inside each FMU's set/doStep/get calls [s], by component name.
    stats : dict
        The algorithm's run statistics; set by the execution when the run ends (a
        Result made otherwise, e.g. by :meth:`from_csv`, has no ``stats``).
    fmu_warnings : list of str
        The warnings the FMUs logged, ``"<instance>: <message>"`` (set when the run ends).
    """

    def __init__(self, name: str, names: list[str], units: list[str], capacity: int = 0):
        self.name = name
        self.names = list(names)
        self.units = list(units)
        self._index = {n: i for i, n in enumerate(self.names)}
        self._data = np.empty((max(capacity, 1), len(names)))
        self._time = np.empty(max(capacity, 1))
        self.n = 0
        self.macro_steps = 0
        self.wall_time_s = 0.0
        self.fmu_seconds: dict[str, float] = {}
        self.fmu_warnings: list[str] = []

    def record(self, t: float, values: np.ndarray) -> None:
        """Append one row (copied).

        Parameters
        ----------
        t : float
            Time of the row [s].
        values : ndarray, shape (len(names),)
            The outputs at ``t``, in the order of ``names``.
        """
        if self.n == len(self._time):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
            self._time = np.concatenate([self._time, np.empty_like(self._time)])
        self._time[self.n] = t
        self._data[self.n] = values
        self.n += 1

    @property
    def time(self) -> np.ndarray:
        """The recorded times.

        Returns
        -------
        ndarray, shape (n,)
            Time of each row [s]; a view of the record (not a copy).
        """
        return self._time[:self.n]

    @property
    def data(self) -> np.ndarray:
        """The recorded values.

        Returns
        -------
        ndarray, shape (n, len(names))
            One row per recorded time, one column per output; a view of the record.
        """
        return self._data[:self.n]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self._data[:self.n, self._index[name]]
        except KeyError:
            raise KeyError(f"no recorded variable {name!r}; recorded: {', '.join(self.names)}") from None

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def unit(self, name: str) -> str:
        """The unit of a recorded output.

        Parameters
        ----------
        name : str
            ``component.variable``.

        Returns
        -------
        str
            Its unit ("" when it has none).

        Raises
        ------
        KeyError
            ``name`` was not recorded (the bare name, unlike ``result[name]``).
        """
        return self.units[self._index[name]]

    # ---- CSV -----------------------------------------------------------------------------
    def to_csv(self, path: str | Path) -> Path:
        """Write ``time [s],comp.var [unit],…``. Written to a temporary file beside
        ``path`` and renamed over it when complete, so an interrupted or failed write
        never leaves a truncated, unparseable results file (nor destroys the old one).

        Values are written with 12 significant digits; missing parent folders are
        created.

        Parameters
        ----------
        path : str or Path
            The CSV file.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        OSError
            The folder or the file cannot be written (the temporary file is removed).
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header = ["time [s]"] + [f"{n} [{u}]" if u else n for n, u in zip(self.names, self.units)]
        tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
        try:
            with open(tmp, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(header)
                block = np.column_stack([self.time, self.data])
                for row in block:
                    w.writerow([f"{v:.12g}" for v in row])
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def from_csv(cls, path: str | Path) -> "Result":
        """Read a results file written by :meth:`to_csv`.

        The first column is taken as the time [s]; the other headers ``name [unit]``
        (or ``name``, no unit) give the outputs. Only the table is restored: the run's
        ``macro_steps``, ``wall_time_s``, ``fmu_seconds`` and ``stats`` are not in it,
        and the values are those written (12 significant digits).

        Parameters
        ----------
        path : str or Path
            The CSV file.

        Returns
        -------
        Result
            Named after the file's stem.

        Raises
        ------
        ValueError
            The file is empty, a value is not numeric, or a row has the wrong number
            of columns (the message names file and line).
        OSError
            The file cannot be opened.
        """
        path = Path(path)
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows:
            raise ValueError(f"{path}:1: empty results file")
        names, units = [], []
        for col in rows[0][1:]:
            if col.endswith("]") and " [" in col:
                n, u = col[:-1].rsplit(" [", 1)
            else:
                n, u = col, ""
            names.append(n)
            units.append(u)
        r = cls(path.stem, names, units, len(rows) - 1)
        for i, row in enumerate(rows[1:], start=2):
            try:
                vals = [float(v) for v in row]
            except ValueError:
                raise ValueError(f"{path}:{i}: non-numeric value") from None
            if len(vals) != len(names) + 1:
                raise ValueError(f"{path}:{i}: {len(vals)} columns, expected {len(names) + 1}")
            r.record(vals[0], np.array(vals[1:]))
        return r

    def plot(self, *names: str, ax=None):
        """Plot the named variables against time (matplotlib axes returned).

        Draws with pyplot on the current backend, whichever it is (a notebook's inline
        one, a window's, ``matplotlib.use("svg")``): it never switches the backend. Without
        a display matplotlib's automatic choice is Agg; ``ax.figure.savefig("x.png")``
        writes the figure on any backend. ``cosimshaft plot RESULTS.csv VAR…`` draws the
        same from a results file, in display units.

        Parameters
        ----------
        *names : str
            Recorded outputs to plot, each labelled ``name [unit]``.
        ax : matplotlib.axes.Axes, optional
            Axes to draw on; None: a new 8 × 4 in figure.

        Returns
        -------
        matplotlib.axes.Axes
            The axes drawn on.

        Raises
        ------
        KeyError
            A name was not recorded.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4))
        for n in names:
            ax.plot(self.time, self[n], label=f"{n} [{self.unit(n)}]")
        ax.set_xlabel("time [s]")
        ax.grid(True, alpha=0.3)
        ax.legend()
        return ax

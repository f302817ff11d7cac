"""Line numbers of the keys of a TOML text (tomllib keeps no positions): so that every
error about a machine file names the file, the line and the key."""
from __future__ import annotations

import re

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-\"'. ]+?)\s*=")


def _parts(dotted: str) -> list[str]:
    return [p.strip().strip("\"'") for p in dotted.split(".")]


class KeyLines:
    """The line (1-based) of every table header and key of a TOML text, by key path.

    A path is a tuple of table names, array indices (0-based) and keys:
    ``("crankshaft", "throw", 2, "phase")`` is the ``phase`` key of the third
    ``[[crankshaft.throw]]`` table.
    """

    def __init__(self, text: str):
        self.lines: dict[tuple, int] = {}
        counts: dict[tuple, int] = {}
        table: tuple = ()
        for no, line in enumerate(text.splitlines(), start=1):
            head = _HEADER.match(line)
            if head and not line.lstrip().startswith("#"):
                names = _parts(head.group(2))
                table = self._resolve(names, counts, array=head.group(1) == "[[")
                self.lines.setdefault(table, no)
                continue
            key = _KEY.match(line)
            if key and not line.lstrip().startswith("#"):
                self.lines.setdefault(table + tuple(_parts(key.group(1))), no)

    def _resolve(self, names: list[str], counts: dict, array: bool) -> tuple:
        """The path of a header: earlier arrays of tables on its way are taken at their
        last entry (as TOML does), the header itself at its next entry if an array."""
        path: tuple = ()
        for i, n in enumerate(names):
            path += (n,)
            last = i == len(names) - 1
            if last and array:
                k = counts.get(path, -1) + 1
                counts[path] = k
                path += (k,)
            elif path in counts:
                path += (counts[path],)
        return path

    def line(self, path: tuple) -> int | None:
        """The line of ``path``, or of its nearest enclosing key or table; None if none."""
        path = tuple(path)
        while path:
            if path in self.lines:
                return self.lines[path]
            path = path[:-1]
        return None

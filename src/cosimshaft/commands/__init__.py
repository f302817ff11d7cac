"""The sub-commands of the ``cosimshaft`` command line, one module each.

Every module named in :data:`COMMANDS` defines ``register(subparsers)``, which adds its
parser(s) with ``set_defaults(fn=...)``; :func:`register_all` calls them in that order
(the order ``cosimshaft --help`` lists them). A new command is a new module here plus
its name in :data:`COMMANDS`. :func:`error` is the one way a command reports refused
input.
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

#: the command modules, in the order of ``cosimshaft --help``
COMMANDS = ("build", "run", "export_ssp", "bearing", "campbell", "study", "sweep", "validate")

#: where ``build`` writes the FMUs and the other commands look for them (relative to the
#: working folder)
DEFAULT_FMU_DIR = Path("build") / "fmus"


def register_all(subparsers) -> None:
    """Add the parsers of every module of :data:`COMMANDS` to ``subparsers``."""
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(subparsers)


def error(msg, command: str = "", status: int = 2) -> int:
    """Print ``cosimshaft[ COMMAND]: error: MSG`` as one line on stderr.

    Parameters
    ----------
    msg : object
        The message (an exception prints as its text).
    command : str, optional
        The sub-command named in the prefix (``"study"`` → ``cosimshaft study: error:``);
        empty for the plain ``cosimshaft: error:``.
    status : int, optional
        The exit status to return: 2 (the default) for refused input, 1 for an
        unexpected error.

    Returns
    -------
    int
        ``status``, for ``return error(...)`` in a command.
    """
    print(f"cosimshaft{' ' + command if command else ''}: error: {msg}", file=sys.stderr)
    return status

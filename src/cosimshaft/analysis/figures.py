"""The one place figures are made and written: matplotlib (on the Agg backend when nobody
chose one and there is no screen), PNG at a report's resolution, the folder created, the
figure closed."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def backend_chosen() -> bool:
    """Whether a matplotlib backend was chosen already: by ``matplotlib.use``, the
    ``MPLBACKEND`` variable, a ``matplotlibrc``, a Jupyter kernel (it sets ``MPLBACKEND``)
    or an earlier automatic resolution (pyplot drew a figure). False while matplotlib's
    backend is still its automatic default (``rcParams["backend"]`` unresolved)."""
    import matplotlib
    try:
        return matplotlib.get_backend(auto_select=False) is not None      # matplotlib >= 3.10
    except TypeError:                                                     # older: the sentinel
        from matplotlib import rcsetup
        sentinel = getattr(rcsetup, "_auto_backend_sentinel", None)
        return dict.__getitem__(matplotlib.rcParams, "backend") is not sentinel


def has_display() -> bool:
    """Whether a GUI backend could open windows here: macOS and Windows always, elsewhere
    when ``DISPLAY`` (X11) or ``WAYLAND_DISPLAY`` is set."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def pyplot():
    """matplotlib.pyplot (imported on first use: the CLI starts fast).

    Selects the Agg backend only when no backend was chosen (:func:`backend_chosen`), there
    is no display (:func:`has_display`) and no Jupyter kernel runs: a backend the user
    chose (``matplotlib.use("svg")``, ``MPLBACKEND``, a notebook's inline one) is left as it
    is, and so is matplotlib's own automatic choice on a desktop (it falls back to Agg by
    itself when no GUI toolkit can be used). Every figure here is written to a file, which
    works on any backend.
    """
    import matplotlib
    if not backend_chosen() and not has_display() and "ipykernel" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path, dpi: int = 110) -> Path:
    """Lay out, write ``path`` (PNG), close the figure; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path

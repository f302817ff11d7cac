"""``Result.plot`` and the analysis figures leave the user's matplotlib backend alone.

Each case runs in a fresh interpreter (the backend is process state): a backend chosen
with ``matplotlib.use`` (svg, pdf) or ``MPLBACKEND`` stays what it was after
``Result.plot`` and after ``figures.pyplot()``; only with no choice and no display does
``figures.pyplot()`` select Agg (matplotlib documents ``get_backend(auto_select=False)``
as None until a backend is chosen or resolved)."""
import os
import subprocess
import sys
import textwrap

import pytest

RESULT = """
import numpy as np
from cosimshaft.cosim.results import Result
r = Result("x", ["a.b"], ["m"], 3)
for k in range(3):
    r.record(0.1 * k, np.array([float(k)]))
"""


def _run(code: str, **env_changes) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY", "WAYLAND_DISPLAY")}
    env.update(env_changes)
    p = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                       env=env, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    return p.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize("backend", ["svg", "pdf"])
def test_result_plot_keeps_a_backend_chosen_with_use(backend):
    got = _run(f"import matplotlib\nmatplotlib.use({backend!r})\n" + RESULT + """
ax = r.plot("a.b")
assert ax.get_lines(), "nothing drawn"
print(matplotlib.get_backend())
""")
    assert got == backend


def test_result_plot_keeps_the_backend_of_mplbackend():
    got = _run(f"""{RESULT}
import matplotlib
r.plot("a.b")
print(matplotlib.get_backend())
""", MPLBACKEND="svg")
    assert got == "svg"


def test_the_analysis_figures_keep_a_chosen_backend_and_still_write_png(tmp_path):
    png = tmp_path / "f.png"
    got = _run(f"""
import matplotlib
matplotlib.use("pdf")
from cosimshaft.analysis.figures import pyplot, save
plt = pyplot()
fig, ax = plt.subplots()
ax.plot([0, 1], [1, 0])
save(fig, {str(png)!r})
print(matplotlib.get_backend())
""")
    assert got == "pdf"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_analysis_figures_select_agg_only_without_a_choice_and_display():
    got = _run("""
import matplotlib
from cosimshaft.analysis.figures import backend_chosen, pyplot
assert not backend_chosen()
pyplot()
print(matplotlib.get_backend(auto_select=False))
""")
    assert got.lower() == "agg"
    # with a display and no choice the choice stays matplotlib's (nothing selected yet)
    got = _run("""
import matplotlib
from cosimshaft.analysis.figures import pyplot
pyplot()
print(matplotlib.get_backend(auto_select=False))
""", DISPLAY=":99")
    assert got == "None"

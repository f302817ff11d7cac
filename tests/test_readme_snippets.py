"""Every ```python block of README.md runs as it is, from a folder that is not the checkout.

Each block runs in a fresh interpreter in an empty temporary working folder; the FMUs a
snippet names as ``build/fmus`` (where ``cosimshaft build`` writes them, relative to the
working folder) are the session's, linked there. No display: matplotlib's own choice."""
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks(text: str) -> list[str]:
    """The bodies of the fenced ```python blocks of a Markdown text, in order."""
    return re.findall(r"^```python[ \t]*\n(.*?)^```[ \t]*$", text, flags=re.S | re.M)


BLOCKS = python_blocks(README.read_text(encoding="utf-8"))


def test_the_readme_has_python_snippets_and_they_are_found():
    assert BLOCKS, "no ```python block in README.md"
    assert python_blocks("x\n```python\na = 1\n```\n```sh\nb\n```\n```python\nc = 2\n```\n") == [
        "a = 1\n", "c = 2\n"]


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_a_readme_python_snippet_runs_from_any_folder(k, fmu_dir, tmp_path):
    work = tmp_path / "work"
    (work / "build").mkdir(parents=True)
    (work / "build" / "fmus").symlink_to(Path(fmu_dir).resolve(), target_is_directory=True)
    script = tmp_path / f"snippet_{k}.py"
    script.write_text(BLOCKS[k], encoding="utf-8")
    env = {n: v for n, v in os.environ.items() if n not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    env["PYTHONPATH"] = ""                     # the installed package, not a path into the checkout
    p = subprocess.run([sys.executable, str(script)], cwd=work, capture_output=True, text=True, env=env,
                       timeout=900)
    assert p.returncode == 0, f"README snippet {k + 1}:\n{BLOCKS[k]}\n{p.stderr[-3000:]}"
    if "out/results.csv" in BLOCKS[k]:
        assert (work / "out" / "results.csv").is_file()

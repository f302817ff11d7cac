"""The package structure README "Architecture" states, checked on the source itself.

Every import statement counts, wherever it stands (module level, inside a function,
under ``if TYPE_CHECKING:``): a lazy import hides a cycle from Python, not from a reader.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "cosimshaft"
#: the package folders and where they are (pyproject's package-dir)
FOLDERS = {"cosimshaft": SRC, "cosimshaft.fmu_definitions": ROOT / "fmus"}

#: package → the cosimshaft packages it may import (besides itself); README "Architecture"
ALLOWED = {
    "cbuild": set(),
    "physics": {"cbuild"},
    "fmubuild": {"cbuild", "physics"},
    "machine": {"physics"},
    "analysis": {"physics"},
    "fmu_definitions": {"cbuild", "physics", "fmubuild"},
}
#: modules every package may import: the package's face (``__version__``)
EVERYWHERE = {"cosimshaft"}


def _module_name(path: Path) -> str:
    for pkg, folder in sorted(FOLDERS.items(), key=lambda kv: -len(kv[0])):
        if path.is_relative_to(folder):
            parts = (*pkg.split("."), *path.relative_to(folder).with_suffix("").parts)
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def _imports(path: Path, name: str) -> set[str]:
    """The cosimshaft modules ``path`` imports (``from . import x`` resolved to modules)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "cosimshaft"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            if base.split(".")[0] != "cosimshaft":
                continue
            for a in node.names:                      # `from pkg import module` names a module
                sub = f"{base}.{a.name}"
                found.add(sub if _is_module(sub) else base)
    return found


def _path(name: str) -> Path:
    for pkg, folder in sorted(FOLDERS.items(), key=lambda kv: -len(kv[0])):
        if name == pkg or name.startswith(pkg + "."):
            return folder.joinpath(*name[len(pkg):].split(".")[1:])
    return Path("/nonexistent")


def _is_module(name: str) -> bool:
    p = _path(name)
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    mods = {_module_name(p): p for folder in FOLDERS.values() for p in folder.rglob("*.py")}
    g = {}
    for name, path in mods.items():
        # a package's __init__ is implied by importing its modules; only real edges count
        g[name] = {m for m in _imports(path, name) if m in mods and m != name}
    return g


def _cycle(g: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``g`` (a list of modules, first == last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (c := visit(m)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(g):
        if n not in state and (c := visit(n)):
            return c
    return None


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_no_import_cycle_in_the_package(graph):
    assert _cycle(graph) is None, " → ".join(_cycle(graph))


def test_lower_packages_import_nothing_above_them(graph):
    bad = []
    for mod, deps in graph.items():
        pkg = mod.split(".")[1] if mod.count(".") else ""
        if pkg not in ALLOWED:
            continue
        for d in deps:
            dpkg = d.split(".")[1] if d.count(".") else ""
            if dpkg != pkg and dpkg not in ALLOWED[pkg] and d not in EVERYWHERE:
                bad.append(f"{mod} imports {d}")
    assert not bad, "\n".join(bad)


def test_the_graph_sees_lazy_and_type_checking_imports(graph):
    # the execution imports the algorithm interface at module level; sweep_run imports
    # the master inside a function: both must be edges, or the checks above see too little
    assert "cosimshaft.cosim.algorithm" in graph["cosimshaft.cosim.execution"]
    assert "cosimshaft.cosim.master" in graph["cosimshaft.cosim.sweep_run"]

"""Python FMUs: pythonfmu packaging plus the fmi2Fatal -> fmi2Error status shim.

``build_python_fmu`` runs pythonfmu's builder on the slave script with a *bundle*: the
cosimshaft modules the script needs (found from its imports, see ``bundle_modules``),
copied under a top-level package name of this FMU's own (``bundle_name``) with their
``cosimshaft`` imports rewritten to it. Why not the cosimshaft package itself: a Python
host with cosimshaft installed (or another FMU's copy already imported) would hand the
slave that package, of another version, instead of the FMU's; and the whole package
(analysis, CasADi models, data) is most of the archive yet unused by the slave.

The archive is then rewritten: pythonfmu's export library becomes
``binaries/linux64/<id>_pythonfmu.so`` and the compiled shim (``c/pyfmu_status_shim.c``,
also shipped under ``sources/``) takes its place as ``<id>.so``. Only linux64 is shimmed
(the only platform built here).

pythonfmu itself keeps its name: the slave derives from ``pythonfmu.Fmi2Slave``, and one
``pythonfmu`` serves every pythonfmu FMU of a process. It comes from the host's Python
when the host imported it before loading the FMU (an installed pythonfmu), otherwise
from the copy pythonfmu's builder puts in ``resources/pythonfmu`` of the first pythonfmu
FMU loaded (its resources/ goes to the front of sys.path). numpy and scipy always come
from the host's Python: they must be installed there.
"""
from __future__ import annotations

import ast
import hashlib
import io
import re
import shutil
import tempfile
import tokenize
import zipfile
from pathlib import Path
from typing import Iterable

from lxml import etree

from ..cbuild.compiler import compile_shared
from .native import C_DIR, fmi_headers_dir

SHIM_C = C_DIR / "pyfmu_status_shim.c"
PACKAGE_DIR = Path(__file__).resolve().parents[1]   # src/cosimshaft
PACKAGE = PACKAGE_DIR.name                          # "cosimshaft"
PLATFORM = "linux64"

#: Put in front of every slave script ({name}: the FMU's bundle package). pythonfmu
#: 0.7.0 runs all its FMUs in one interpreter, prepends the instance's resources/ folder
#: to sys.path and compiles the script afresh for every instance, so the script's imports
#: run again each time. Still needed with a bundle of our own name: once a host has freed
#: the FMU and deleted its folder (fmpy's simulate_fmu does), the bundle stays in
#: sys.modules with its __path__ in the deleted folder, so a bundled module not imported
#: yet (a lazy import inside a function) could no longer be found on the next load of the
#: same FMU. Forget a bundle whose files are gone, so this load imports its own fresh
#: copy; one still on disk (the same FMU loaded twice) is kept. Being named after the
#: bundle's content, that kept copy is the same code.
SCRIPT_PREAMBLE = """\
import os as _os, sys as _sys
if not _os.path.exists(getattr(_sys.modules.get({name!r}), "__file__", None) or _os.curdir):
    for _name in [n for n in _sys.modules if n.split(".")[0] == {name!r}]:
        del _sys.modules[_name]
"""


def compile_shim(out: Path, cc: str = "gcc") -> Path:
    """Compile the status shim into ``out`` (a ``.so`` path)."""
    return compile_shared([SHIM_C], [fmi_headers_dir()], out, cc=cc, libs=("-ldl", "-lpthread"))


def _model_identifier(z: zipfile.ZipFile) -> str:
    md = etree.fromstring(z.read("modelDescription.xml"))
    return md.find("CoSimulation").get("modelIdentifier")


def add_status_shim(fmu: Path, cc: str = "gcc") -> Path:
    """Rewrite ``fmu`` in place so that the shim wraps pythonfmu's binary."""
    fmu = Path(fmu)
    with tempfile.TemporaryDirectory(prefix="cosimshaft_shim_") as tmp:
        tmp = Path(tmp)
        with zipfile.ZipFile(fmu) as z:
            ident = _model_identifier(z)
            shim = compile_shim(tmp / f"{ident}.so", cc=cc)
            orig = f"binaries/{PLATFORM}/{ident}.so"
            if orig not in z.namelist():
                raise FileNotFoundError(f"{fmu.name}: no {orig}")
            if f"binaries/{PLATFORM}/{ident}_pythonfmu.so" in z.namelist():
                raise ValueError(f"{fmu.name}: already shimmed")
            new = tmp / fmu.name
            with zipfile.ZipFile(new, "w", zipfile.ZIP_DEFLATED) as out:
                for info in z.infolist():
                    data = z.read(info)
                    name = info.filename
                    if name == orig:
                        name = f"binaries/{PLATFORM}/{ident}_pythonfmu.so"
                    out.writestr(name, data)
                out.write(shim, orig)
                out.write(SHIM_C, f"sources/{SHIM_C.name}")
        shutil.move(new, fmu)
    return fmu


# ---- the bundle: the cosimshaft modules a slave script needs ------------------------------
def _module_file(name: str) -> Path | None:
    """The source file of cosimshaft module ``name`` (a package's ``__init__.py``), or
    None when ``name`` is no module of the package (e.g. a class imported from one)."""
    rel = Path(*name.split(".")[1:])
    init = PACKAGE_DIR / rel / "__init__.py"
    if init.is_file():
        return init
    mod = PACKAGE_DIR / rel.parent / f"{rel.name}.py" if rel.parts else None
    return mod if mod is not None and mod.is_file() else None


def _is_ours(name: str | None) -> bool:
    return bool(name) and name.split(".")[0] == PACKAGE


def _absolute(node: ast.ImportFrom, module: str | None, is_package: bool) -> str | None:
    """The absolute module name a ``from ... import`` names; ``module`` is the name of the
    importing module (None for the slave script, which is no package member)."""
    if not node.level:
        return node.module
    if module is None:
        raise ValueError(f"relative import (line {node.lineno}) in a slave script")
    parts = module.split(".") if is_package else module.split(".")[:-1]
    if node.level - 1 >= len(parts):
        raise ValueError(f"{module}: relative import beyond the top-level package (line {node.lineno})")
    base = ".".join(parts[:len(parts) - node.level + 1])
    return f"{base}.{node.module}" if node.module else base


def _imported(tree: ast.AST, module: str | None = None, is_package: bool = False) -> dict[str, bool]:
    """cosimshaft modules named by the imports anywhere in ``tree`` (also inside
    functions: a lazy import is needed just the same) -> whether the name must be a
    module (False for ``from X import y``'s ``X.y``, which may be an attribute of X)."""
    found: dict[str, bool] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update({a.name: True for a in node.names if _is_ours(a.name)})
        elif isinstance(node, ast.ImportFrom):
            base = _absolute(node, module, is_package)
            if _is_ours(base):
                found[base] = True
                for a in node.names:
                    found.setdefault(f"{base}.{a.name}", False)
    return found


def _with_parents(name: str) -> list[str]:
    """``a.b.c`` -> ``a``, ``a.b``, ``a.b.c``: importing a module runs its packages'
    ``__init__`` first, so they belong to the bundle too."""
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts) + 1)]


def bundle_modules(script: Path) -> dict[str, Path]:
    """Every cosimshaft module the slave ``script`` needs: its own cosimshaft imports,
    then recursively the absolute and relative cosimshaft imports of those modules, with
    the packages on the way (module name -> source file, sorted by name).

    Only import statements are followed: a module reached otherwise (importlib, a
    string) or a data file read next to a module is not bundled."""
    wanted = _imported(ast.parse(Path(script).read_text(), str(script)))
    found: dict[str, Path] = {}
    while wanted:
        name, required = wanted.popitem()
        path = _module_file(name)
        if path is None:
            if required:
                raise ModuleNotFoundError(f"{script}: imports {name}, not found in {PACKAGE_DIR}")
            continue
        for needed in (n for n in _with_parents(name) if n not in found):
            found[needed] = path = _module_file(needed)
            if path is None:      # a folder without __init__.py (namespace package)
                raise ModuleNotFoundError(f"{script}: {needed} has no __init__.py in {PACKAGE_DIR}")
            tree = ast.parse(path.read_text(), str(path))
            for more, req in _imported(tree, needed, path.name == "__init__.py").items():
                if more not in found:
                    wanted[more] = wanted.get(more, False) or req
    return dict(sorted(found.items()))


def bundle_name(script: Path, modules: dict[str, Path]) -> str:
    """The FMU's own top-level package name: the script's name (``torque_replay_fmu`` ->
    ``torque_replay``) and a digest of the bundled sources, so no other package, other
    FMU or other build of this one uses it (two FMUs with the same name hold the same
    code, which makes sharing it in one process harmless)."""
    digest = hashlib.sha256()
    for name, path in modules.items():
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    stem = re.sub(r"\W", "_", Path(script).stem).removesuffix("_fmu")
    return f"{PACKAGE}_fmu_{stem}_{digest.hexdigest()[:8]}"


def _char_col(line: str, byte_col: int) -> int:
    """ast's column (UTF-8 bytes) as a column in characters, as tokenize counts."""
    return len(line.encode()[:byte_col].decode())


def _import_statements(tree: ast.AST, lines: list[str]) -> list[tuple[tuple, tuple, ast.stmt]]:
    """(start, end, node) of every ``import`` / ``from ... import`` in ``tree``, as
    (row, character column) positions."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            start = (node.lineno, _char_col(lines[node.lineno - 1], node.col_offset))
            end = (node.end_lineno, _char_col(lines[node.end_lineno - 1], node.end_col_offset))
            found.append((start, end, node))
    return found


def _statement_at(statements, pos):
    return next((node for start, end, node in statements if start <= pos < end), None)


def _name_edits(source: str, statements, new: str) -> list[tuple[tuple, int, str]]:
    """Where the top-level name ``cosimshaft`` of an imported module stands: after
    ``from`` (an absolute from-import) or after ``import`` / ``,`` in an ``import``
    statement. Names after ``as`` and names imported *from* a module stay."""
    edits, prev = [], None
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.NL, tokenize.COMMENT):
            continue
        if tok.type == tokenize.NAME and tok.string == PACKAGE and prev is not None:
            node = _statement_at(statements, tok.start)
            if (isinstance(node, ast.ImportFrom) and prev.string == "from"
                    or isinstance(node, ast.Import) and prev.string in ("import", ",")):
                edits.append((tok.start, len(PACKAGE), new))
        prev = tok
    return edits


def _alias_edits(statements, new: str) -> list[tuple[tuple, int, str]]:
    """``import cosimshaft.x`` binds the name ``cosimshaft``, which the module's code then
    uses (``cosimshaft.x.f()``): bind it to the bundle, on the statement's own line end."""
    edits = []
    for _, end, node in statements:
        if isinstance(node, ast.Import) and any(_is_ours(a.name) and a.asname is None for a in node.names):
            edits.append((end, 0, f"; import {new} as {PACKAGE}"))
    return edits


def rewrite_imports(source: str, new: str) -> str:
    """``source`` with its absolute cosimshaft imports importing package ``new`` instead;
    nothing else changes (relative imports, strings, comments, layout and line numbers)."""
    lines = source.splitlines(keepends=True)
    statements = _import_statements(ast.parse(source), lines)
    edits = _name_edits(source, statements, new) + _alias_edits(statements, new)
    for (row, col), length, text in sorted(edits, reverse=True):
        line = lines[row - 1]
        lines[row - 1] = line[:col] + text + line[col + length:]
    return "".join(lines)


def write_bundle(modules: dict[str, Path], name: str, dest: Path) -> Path:
    """Write ``modules`` as package ``name`` into folder ``dest``, imports rewritten;
    returns the package folder."""
    root = Path(dest) / name
    for path in modules.values():
        target = root / path.relative_to(PACKAGE_DIR)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(rewrite_imports(path.read_text(), name))
    return root


def build_python_fmu(script: Path, out_dir: Path, project_files: Iterable[Path] = (),
                     cc: str = "gcc") -> Path:
    """Build the pythonfmu FMU of ``script`` (a CosimSlave subclass; its module name
    must be unique among the FMUs loaded in one process) into ``out_dir``, carrying the
    bundle of the cosimshaft modules it imports and ``project_files``, with the status
    shim; returns its path. The script keeps its name (pythonfmu's module name) and stays
    a top-level ``.py`` of resources/, beside the bundle's package folder."""
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cosimshaft_pkg_") as tmp:
        slave, bundle = _slave_and_bundle(Path(script), Path(tmp))
        fmu = FmuBuilder.build_FMU(slave, dest=out_dir, project_files=[*bundle, *map(Path, project_files)])
    return add_status_shim(Path(fmu), cc=cc)


def _slave_and_bundle(script: Path, tmp: Path) -> tuple[Path, list[Path]]:
    """Write into ``tmp`` the slave script as the FMU runs it (same file name: pythonfmu's
    module name) and its bundle; returns (script, [bundle folder], or [] for a script
    that imports nothing of cosimshaft, which needs neither bundle nor preamble)."""
    modules = bundle_modules(script)
    slave = tmp / script.name
    if not modules:
        shutil.copyfile(script, slave)
        return slave, []
    name = bundle_name(script, modules)
    slave.write_text(SCRIPT_PREAMBLE.format(name=name) + rewrite_imports(script.read_text(), name))
    return slave, [write_bundle(modules, name, tmp)]

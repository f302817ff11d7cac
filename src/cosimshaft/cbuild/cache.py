"""Compile C once per input and cache the shared library: the one place that does it.

Why one helper: the Reynolds SOR kernel, the crank train's stepper, the monolithic
model and the fixed-step master's hot loop are all C compiled on first use; each had its
own cache folder logic, hash and atomic-rename dance. Here the cache key is derived from
everything that decides the binary (the compiler, its flags and libraries, every source's
name and text, the caller's extra key), so a changed input can never pick up a stale
library, and the build goes into a private temporary folder renamed into place when
complete, so two processes building at once both end up with one whole library.

Layout: ``cache_root()/<kind>/<hash>/<name>.so``, the sources it was built from beside
it. The compiler call itself is :func:`cosimshaft.cbuild.compiler.compile_shared`.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Sequence, Tuple, Union

from .compiler import CFLAGS, compile_shared

#: a source: a file (copied into the build folder), or (file name, text) for generated C
Source = Union[Path, Tuple[str, str]]
#: sources written on demand: ``write(build_dir) -> files to compile`` (needs a ``key``)
Writer = Callable[[Path], Sequence[Path]]

HASH_LEN = 16


def cache_root() -> Path:
    """``build/`` of the source tree (``$COSIMSHAFT_CACHE`` overrides; a user temp
    folder when the tree is not writable, e.g. an installed package)."""
    env = os.environ.get("COSIMSHAFT_CACHE")
    if env:
        return Path(env)
    root = Path(__file__).resolve().parents[3]
    if (root / "pyproject.toml").exists() and os.access(root, os.W_OK):
        return root / "build"
    return Path(tempfile.gettempdir()) / "cosimshaft-build"


def compile_cached(kind: str, name: str, sources: Sequence[Source] | Writer, *,
                   include_dirs: Sequence[Path] = (), flags: Sequence[str] | None = None,
                   libs: Sequence[str] = ("-lm",), cc: str = "gcc", key: str = "",
                   root: Path | None = None) -> Path:
    """Path of ``<name>.so`` built from ``sources``, compiled only when no library for
    the same inputs is cached (``root`` overrides :func:`cache_root`).

    ``sources``: files and/or ``(file name, text)`` pairs; the ``.c`` ones are compiled,
    the others (headers) are only written beside them, the build folder coming first on
    the include path. Or a callable writing the sources into the build folder and
    returning the files to compile, for sources expensive to produce (generated code):
    it runs only on a cache miss, and ``key`` must then identify what it writes.
    ``flags`` default to :data:`cosimshaft.cbuild.compiler.CFLAGS`. Raises RuntimeError
    (compiler output) when the compilation fails, OSError without the compiler.
    """
    flags = tuple(CFLAGS if flags is None else flags)
    if callable(sources) and not key:
        raise ValueError("sources written on demand need a key describing them")
    items = None if callable(sources) else [_as_text(s) for s in sources]
    digest = _digest(cc, flags, tuple(libs), [str(d) for d in include_dirs], items, key)
    base = Path(root or cache_root()) / kind
    return cached_build(base / digest, f"{name}.so",
                        lambda tmp: _compile(tmp, f"{name}.so", sources if items is None else items,
                                             include_dirs, flags, libs, cc))


def cached_build(final: Path, filename: str, build: Callable[[Path], None]) -> Path:
    """``final/filename``, made by ``build(tmp)`` into a fresh folder beside ``final``
    that is then renamed to ``final`` (atomic: readers never see a half-built folder;
    when another process got there first its folder wins and ours is dropped)."""
    target = final / filename
    if target.exists():
        return target
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}-", dir=final.parent))
    try:
        build(tmp)
        try:
            os.rename(tmp, final)
        except OSError:                  # built concurrently: theirs is as good as ours
            if not target.exists():
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return target


def _as_text(source: Source) -> tuple[str, str]:
    """(file name, text) of a source; a file is read now, so its content is hashed."""
    if isinstance(source, (str, os.PathLike)):
        p = Path(source)
        return p.name, p.read_text(encoding="utf-8")
    name, text = source
    return str(name), text


def _digest(cc, flags, libs, include_dirs, items, key: str) -> str:
    """Hash of every input of the compilation (length-prefixed, so no two input lists
    give the same byte stream)."""
    h = hashlib.sha256()
    parts = [cc, repr(flags), repr(libs), repr(include_dirs), key]
    for name, text in items or ():
        parts += [name, text]
    for part in parts:
        data = part.encode()
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()[:HASH_LEN]


def _compile(build_dir: Path, filename: str, sources, include_dirs, flags, libs, cc) -> None:
    """Write the sources into build_dir and compile the ``.c`` ones into build_dir/filename."""
    if callable(sources):
        c_files = [Path(p) for p in sources(build_dir)]
    else:
        c_files = []
        for name, text in sources:
            (build_dir / name).write_text(text, encoding="utf-8")
            if name.endswith(".c"):
                c_files.append(build_dir / name)
    compile_shared(c_files, [build_dir, *map(Path, include_dirs)], build_dir / filename,
                   cc=cc, libs=tuple(libs), flags=list(flags))

"""Code hashes for the rules: the library code a rule's script runs, found from its imports.

Snakemake reruns a rule when its script changes, not when a module the script imports changes.
Each rule therefore receives, as a parameter, :func:`script_code_hash` of its own script: a hash
of every ``armocap`` module the script imports, followed transitively (with the ``__init__.py``
of every package on the way, which an import runs too). No list is kept by hand, so an edit under
``src/`` reruns exactly the rules whose scripts import the edited module, directly or not.

Finding the imports means parsing every module, about 0.3 s for the whole package, which a
Snakefile would pay on every invocation (a no-op rerun included).  :func:`use_import_cache`
keeps the parsed import sets in a JSON file keyed by the SHA-256 of each file's text: a file is
parsed again only when its text changes, and the hashes are the same with or without the cache.
"""

from __future__ import annotations

import ast
import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterable, Iterator
from functools import cache
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The ``armocap`` package directory whose files are hashed."""

_CACHE_VERSION = 1
_CACHE_MAX = 2000
"""Entries kept beyond the ones this process used: every edit adds one, so past this many the
file keeps only the text versions that the current run looked up."""
_cache_file: Path | None = None
_cache: dict[str, list[str]] = {}
_used: set[str] = set()
_unsaved = False  # parsed import sets not yet written to the cache file


def use_import_cache(path: str | Path | None) -> None:
    """Keep the parsed import sets in ``path`` (a JSON file, created with its directory when
    first written; None: no file).  An unreadable or foreign file is ignored and rewritten."""
    global _cache_file, _cache, _unsaved
    _cache_file = None if path is None else Path(path)
    _cache = {}
    _unsaved = False
    _used.clear()
    if _cache_file is None:
        return
    try:
        data = json.loads(_cache_file.read_text())
    except (OSError, ValueError):
        return
    if (
        isinstance(data, dict)
        and data.get("version") == _CACHE_VERSION
        and isinstance(data.get("imports"), dict)
    ):
        _cache = {k: v for k, v in data["imports"].items() if isinstance(v, list)}


def _save_cache() -> None:
    """Write the cache atomically (a concurrent Snakemake in the same directory loses at most
    an entry, which is parsed again)."""
    if _cache_file is None:
        return
    tmp = None
    try:
        _cache_file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=_cache_file.parent, prefix=_cache_file.name, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            kept = _cache if len(_cache) <= _CACHE_MAX else {k: _cache[k] for k in _used}
            json.dump({"version": _CACHE_VERSION, "imports": dict(sorted(kept.items()))}, f)
        os.replace(tmp, _cache_file)
    except OSError:  # a cache that cannot be written costs time, never a result
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def _module_file(name: str) -> Path | None:
    rel = name.split(".")[1:]
    base = PACKAGE_DIR.joinpath(*rel) if rel else PACKAGE_DIR
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def imported_modules(path: Path) -> set[str]:
    """The ``armocap`` modules a Python file imports (``from a.b import c`` also names ``a.b.c``,
    which is a module when ``c`` is one), with every package above each of them.

    Parsed once per file version in a process (keyed by its modification time and size): a
    Snakefile asks for every rule's closure, and the closures share most modules."""
    st = Path(path).stat()
    return set(_imported_modules(str(path), st.st_mtime_ns, st.st_size))


@cache
def _imported_modules(path: str, mtime_ns: int, size: int) -> frozenset[str]:
    text = Path(path).read_text()
    key = hashlib.sha256(text.encode()).hexdigest()
    _used.add(key)
    if key in _cache:
        return frozenset(_cache[key])
    found: set[str] = set()
    for node in _statements(ast.parse(text, filename=path).body):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "armocap"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "armocap":
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    parents = {".".join(m.split(".")[:i]) for m in found for i in range(1, m.count(".") + 1)}
    modules = frozenset(found | parents)
    if _cache_file is not None:
        global _unsaved
        _cache[key] = sorted(modules)
        _unsaved = True  # written once per closure (script_closure), not once per parse
    return modules


def _statements(body: Iterable[ast.stmt]) -> Iterator[ast.stmt]:
    """Every statement of ``body``, nested ones included (an import is always a statement, so
    the expressions, most of a tree, need no visit)."""
    for node in body:
        yield node
        for field in ("body", "orelse", "finalbody"):
            inner = getattr(node, field, None)
            if isinstance(inner, list):
                yield from _statements(inner)
        for handler in getattr(node, "handlers", None) or ():
            yield from _statements(handler.body)
        for case in getattr(node, "cases", None) or ():
            yield from _statements(case.body)


def module_closure(modules: Iterable[str]) -> list[Path]:
    """The files of ``modules`` and of every ``armocap`` module they import, transitively."""
    todo = [m if m.split(".")[0] == "armocap" else f"armocap.{m}" for m in modules]
    todo.append("armocap")
    seen: dict[str, Path] = {}
    while todo:
        name = todo.pop()
        path = _module_file(name)
        if path is None or str(path) in seen:
            continue
        seen[str(path)] = path
        todo.extend(imported_modules(path))
    return sorted(seen.values())


def script_closure(script: str | Path) -> list[Path]:
    """The library files that running ``script`` (a workflow script) imports, transitively."""
    global _unsaved
    files = module_closure(sorted(imported_modules(Path(script))))
    if _unsaved:
        _save_cache()
        _unsaved = False
    return files


@cache
def _hash_files(files: tuple[Path, ...]) -> str:
    h = hashlib.sha256()
    for path in files:
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def script_code_hash(script: str | Path) -> str:
    """Short SHA-256 of the library source that ``script`` imports (see :func:`script_closure`)."""
    return _hash_files(tuple(script_closure(Path(script).resolve())))

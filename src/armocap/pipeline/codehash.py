"""Code hashes for the rules: the library code a rule's script runs, found from its imports.

Snakemake reruns a rule when its script changes, not when a module the script imports changes.
Each rule therefore receives, as a parameter, :func:`script_code_hash` of its own script: a hash
of every ``armocap`` module the script imports, followed transitively (with the ``__init__.py``
of every package on the way, which an import runs too). No list is kept by hand, so an edit under
``src/`` reruns exactly the rules whose scripts import the edited module, directly or not.
"""

from __future__ import annotations

import ast
import hashlib
from collections.abc import Iterable
from functools import cache
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The ``armocap`` package directory whose files are hashed."""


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
    tree = ast.parse(Path(path).read_text(), filename=path)
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "armocap"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "armocap":
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    parents = {".".join(m.split(".")[:i]) for m in found for i in range(1, m.count(".") + 1)}
    return frozenset(found | parents)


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
    return module_closure(sorted(imported_modules(Path(script))))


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

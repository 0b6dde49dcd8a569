"""The package's architecture holds: layers, light imports, and code hashes that follow imports.

- No module imports from a higher layer (the order is the pipeline's: ground floor, io,
  preprocess, model, mechanics, ocp, analysis, plots, pipeline, synth).
- The library never imports Snakemake; ``import armocap`` imports nothing heavy; a solve job's
  imports load neither pandas nor matplotlib (each costs its start-up on 78 jobs).
- A rule's code hash is the import closure of its own script: it changes exactly when a module
  the script imports, directly or not, changes.
"""

from __future__ import annotations

import ast
import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from armocap.pipeline import codehash
from armocap.provenance import git_commit, versions

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "armocap"
SCRIPTS = ROOT / "workflow" / "scripts"

LAYERS = [
    "",
    "io",
    "preprocess",
    "model",
    "mechanics",
    "calibration",
    "ocp",
    "analysis",
    "plots",
    "pipeline",
    "synth",
]
"""Subpackages from the bottom up; "" is the ground floor (errors, files, config, names, ...)."""


def layer_of(module: str) -> int:
    parts = module.split(".")
    sub = parts[1] if len(parts) > 2 or (len(parts) == 2 and (PACKAGE / parts[1]).is_dir()) else ""
    return LAYERS.index(sub)


def library_modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


def imports_of(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def test_every_subpackage_is_a_known_layer() -> None:
    subs = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert subs == set(LAYERS) - {""}


def test_no_import_runs_from_a_lower_layer_to_a_higher_one() -> None:
    upward = []
    for module, path in library_modules().items():
        for imported in imports_of(path):
            if imported.split(".")[0] != "armocap" or imported == "armocap":
                continue
            if layer_of(imported) > layer_of(module):
                upward.append(f"{module} imports {imported}")
    assert not upward, upward


def test_the_library_never_imports_snakemake() -> None:
    offenders = [
        m for m, p in library_modules().items() if any(i.split(".")[0] == "snakemake" for i in imports_of(p))
    ]
    assert not offenders


def loaded_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys\nprint(' '.join(sorted(sys.modules)))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(out.stdout.split())


HEAVY = {"numpy", "pandas", "matplotlib", "casadi", "scipy", "jsonschema", "yaml", "ezc3d"}


def test_import_armocap_imports_nothing_heavy() -> None:
    assert not loaded_after("import armocap") & HEAVY


def script_imports(name: str) -> str:
    """The import statements of workflow/scripts/<name>.py, as code to run."""
    tree = ast.parse((SCRIPTS / f"{name}.py").read_text())
    return "\n".join(ast.unparse(n) for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom))


@pytest.mark.parametrize("script", ["solve", "marker_fit"])
def test_a_solve_job_loads_neither_pandas_nor_matplotlib(script) -> None:
    loaded = loaded_after(script_imports(script))
    assert "casadi" in loaded  # the imports really ran
    assert not loaded & {"pandas", "matplotlib", "jsonschema", "yaml", "ezc3d"}


def test_the_solve_script_closure_is_the_solver_stack_only() -> None:
    closure = {p.relative_to(PACKAGE).as_posix() for p in codehash.script_closure(SCRIPTS / "solve.py")}
    assert {"ocp/steps.py", "ocp/problem.py", "mechanics/dnsm.py", "model/arm.py", "io/tables.py"} <= closure
    assert {"__init__.py", "ocp/__init__.py", "mechanics/__init__.py", "names.py", "measures.py"} <= closure
    # the solves read the clean table, not the recording: the readers and the cleaner are not theirs
    assert not closure & {"io/readers.py", "preprocess/cleaning.py", "config.py", "plots/paper.py"}


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    dest = tmp_path / "armocap"
    shutil.copytree(codehash.PACKAGE_DIR, dest, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(codehash, "PACKAGE_DIR", dest)
    codehash._hash_files.cache_clear()
    yield dest
    codehash._hash_files.cache_clear()


def test_a_hash_changes_exactly_when_its_closure_changes(package_copy) -> None:
    scripts = sorted(p.stem for p in SCRIPTS.glob("*.py"))
    closures = {s: {p.name for p in codehash.script_closure(SCRIPTS / f"{s}.py")} for s in scripts}
    before = {s: codehash.script_code_hash(SCRIPTS / f"{s}.py") for s in scripts}
    edited = package_copy / "mechanics" / "dnsm.py"
    edited.write_text(edited.read_text() + "\n# an edit\n")
    codehash._hash_files.cache_clear()
    after = {s: codehash.script_code_hash(SCRIPTS / f"{s}.py") for s in scripts}
    changed = {s for s in scripts if before[s] != after[s]}
    assert changed == {s for s in scripts if "dnsm.py" in closures[s]}
    assert {"solve", "marker_fit", "ik"} <= changed and not {"clean", "sta_stats", "summary"} & changed


def test_the_import_cache_gives_the_same_hashes_and_follows_edits(
    package_copy, tmp_path, monkeypatch
) -> None:
    """Kept between runs, keyed by each file's text: the same hashes as parsing, no parse on a
    second run, a new import seen after an edit, and a damaged cache file ignored."""
    scripts = sorted(SCRIPTS.glob("*.py"))

    def hashes() -> dict[str, str]:
        codehash._imported_modules.cache_clear()
        codehash._hash_files.cache_clear()
        return {s.stem: codehash.script_code_hash(s) for s in scripts}

    cache = tmp_path / "cache" / "code_imports.json"
    codehash.use_import_cache(None)
    parsed = hashes()
    codehash.use_import_cache(cache)
    assert hashes() == parsed and cache.is_file()
    codehash.use_import_cache(cache)  # a new run: every import set comes from the file
    with monkeypatch.context() as m:
        m.setattr(codehash.ast, "parse", lambda *a, **k: pytest.fail("parsed although cached"))
        assert hashes() == parsed
    # an edit that adds an import: parsed again, and the closure grows by that module
    edited = package_copy / "names.py"
    edited.write_text(edited.read_text() + "\nfrom armocap.plots import style  # noqa\n")
    codehash.use_import_cache(cache)
    after = hashes()
    closure = {p.relative_to(package_copy).as_posix() for p in codehash.script_closure(SCRIPTS / "solve.py")}
    assert "plots/style.py" in closure and after["solve"] != parsed["solve"]
    # past its size limit the file keeps only the entries this run used
    codehash.use_import_cache(cache)
    monkeypatch.setattr(codehash, "_CACHE_MAX", 10)
    codehash._cache.update({f"stale{i}": [] for i in range(20)})
    (package_copy / "names.py").write_text(edited.read_text() + "\n# another edit\n")
    hashes()
    kept = json.loads(cache.read_text())["imports"]
    new_text = hashlib.sha256((package_copy / "names.py").read_text().encode()).hexdigest()
    assert not any(k.startswith("stale") for k in kept) and new_text in kept and set(kept) <= codehash._used
    codehash.use_import_cache(None)
    reference = hashes()  # parsed, no cache
    cache.write_text("{not json")
    codehash.use_import_cache(cache)
    assert hashes() == reference
    codehash.use_import_cache(None)
    codehash._imported_modules.cache_clear()


def test_every_rule_hashes_its_own_script() -> None:
    """Each rule with a script passes ``code=script_code("<that script>")``: no list by hand."""
    rules = ROOT.glob("workflow/rules/*.smk")
    blocks = [  # a checkpoint is a rule too
        b for f in rules for b in re.split(r"(?m)^(?=rule |checkpoint )", f.read_text())
        if b.startswith(("rule ", "checkpoint "))
    ]  # fmt: skip
    checked = set()  # calibrate and calibrate_subject run one script
    for block in blocks:
        script = re.search(r'script:\s*\n\s*"\.\./scripts/(\w+)\.py"', block)
        if script:
            assert f'code=script_code("{script.group(1)}")' in block, block.splitlines()[0]
            checked.add(script.group(1))
    assert checked == {p.stem for p in SCRIPTS.glob("*.py")}


def test_versions_and_commit_are_reported() -> None:
    v = versions()
    assert v["casadi"] != "not installed" and v["numpy"] != "not installed"
    assert isinstance(git_commit(), str)

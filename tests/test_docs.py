"""The documentation a newcomer reads: short README, every config key listed, links that resolve.

Fast and self-contained: reads files only, runs no pipeline.
"""

from __future__ import annotations

import ast
import re
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
README_LIMIT_BYTES = 12_000
"""README.md's hard limit: 12 KB, counted in bytes."""
DOCS = (
    "README.md",
    "config/README.md",
    *sorted(p.relative_to(ROOT).as_posix() for p in ROOT.glob("docs/*.md")),
)
"""The Markdown files a user reads."""
FORBIDDEN = ("DESIGN.md", "STYLE.md", "../shared")
"""Files outside what the repository ships; documentation must not send a reader there."""
PLACEHOLDERS = {"trials": "<trial>", "subjects": "<subject>"}
"""How config/README.md writes the free-form key under a mapping (a trial's name)."""

FENCE = re.compile(r"^\s*(```|~~~)")
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
CODE_SPAN = re.compile(r"`+[^`]*`+")
CITED_ANCHOR = re.compile(r"\bdocs/[\w./-]+\.md#[\w-]+")


def prose_lines(text: str) -> Iterator[str]:
    """The lines of a Markdown text outside fenced code blocks."""
    fenced = False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            yield line


def github_anchor(heading: str) -> str:
    """GitHub's anchor of a heading: inline markup removed, lower case, punctuation dropped, spaces to '-'."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text only
    text = re.sub(r"<[^>]+>", "", text).replace("`", "").strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """Every anchor of a Markdown file: its headings (GitHub numbers repeats -1, -2, ...) and HTML ids."""
    text = path.read_text(encoding="utf-8")
    found: set[str] = set()
    seen: dict[str, int] = {}
    for line in prose_lines(text):
        m = re.match(r"^\s{0,3}#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            base = github_anchor(m.group(1))
            count = seen.get(base, 0)
            seen[base] = count + 1
            found.add(base if count == 0 else f"{base}-{count}")
    found |= set(re.findall(r"<a\s+(?:id|name)=\"([^\"]+)\"", text))
    return found


def links(path: Path) -> Iterator[str]:
    """The link and image targets of a Markdown file (outside code)."""
    for line in prose_lines(path.read_text(encoding="utf-8")):
        yield from LINK.findall(CODE_SPAN.sub("", line))


def schema_paths(schema: dict) -> Iterator[str]:
    """Every property path of the config schema: properties, a mapping's free keys, array items."""
    definitions = schema.get("definitions", {})

    def deref(node: object) -> object:
        while isinstance(node, dict) and "$ref" in node:
            node = definitions[node["$ref"].rsplit("/", 1)[-1]]
        return node

    def walk(node: object, prefix: str) -> Iterator[str]:
        node = deref(node)
        if not isinstance(node, dict):
            return
        for name, sub in node.get("properties", {}).items():
            path = f"{prefix}.{name}" if prefix else name
            yield path
            yield from walk(sub, path)
        free = node.get("additionalProperties")
        if isinstance(free, dict):
            yield from walk(free, f"{prefix}.{PLACEHOLDERS.get(prefix, '<name>')}")
        items = node.get("items")
        if isinstance(items, dict):
            yield from walk(items, f"{prefix}[]")

    yield from walk(schema, "")


def tracked_markdown() -> list[Path]:
    """The repository's Markdown files under version control (the user-facing ones without git)."""
    try:
        done = subprocess.run(
            ["git", "ls-files", "-z", "--", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True
        )
        names = [n for n in done.stdout.split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        names = []
    return sorted(p for p in {ROOT / n for n in (*names, *DOCS)} if p.is_file())


def docstrings(path: Path) -> Iterator[tuple[int, str]]:
    """(line, text) of every string statement of a module: module, class, function and attribute docstrings."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Expr)
            and isinstance(node.value, ast.Constant)
            and isinstance(node.value.value, str)
        ):
            yield node.lineno, node.value.value


def test_readme_is_at_most_12_kb() -> None:
    size = (ROOT / "README.md").stat().st_size
    assert size <= README_LIMIT_BYTES, f"README.md is {size} bytes, the limit is {README_LIMIT_BYTES}"


def test_every_config_key_is_in_the_config_readme() -> None:
    schema = yaml.safe_load((ROOT / "config" / "schema.yaml").read_text(encoding="utf-8"))
    catalog = (ROOT / "config" / "README.md").read_text(encoding="utf-8")
    paths = list(schema_paths(schema))
    assert "trials.<trial>.window" in paths and "solver.sqpmethod.hessian_shift" in paths  # the walk works
    missing = [p for p in paths if f"`{p}`" not in catalog]
    assert not missing, f"config/README.md does not name these keys: {missing}"


def test_markdown_never_points_outside_the_repository() -> None:
    offending = [
        f"{path.relative_to(ROOT)}:{number}: {word}"
        for path in tracked_markdown()
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        for word in FORBIDDEN
        if word in line
    ]
    assert not offending, "\n".join(offending)


def test_docstrings_never_point_outside_the_repository() -> None:
    offending = [
        f"{path.relative_to(ROOT)}:{line}: {word}"
        for path in sorted((ROOT / "src").rglob("*.py"))
        for line, text in docstrings(path)
        for word in FORBIDDEN
        if word in text
    ]
    assert not offending, "\n".join(offending)


def cited_anchors() -> Iterator[tuple[str, str]]:
    """(where, 'docs/x.md#anchor') for every such citation in src/ and in the docs."""
    files = [*sorted((ROOT / "src").rglob("*.py")), *(ROOT / d for d in DOCS)]
    for path in files:
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for cited in CITED_ANCHOR.findall(line):
                yield f"{path.relative_to(ROOT)}:{number}", cited


def test_every_cited_docs_anchor_resolves() -> None:
    broken = []
    for where, cited in cited_anchors():
        name, anchor = cited.split("#", 1)
        target = ROOT / name
        if not target.is_file():
            broken.append(f"{where}: {cited} (no such file)")
        elif anchor not in anchors(target):
            broken.append(f"{where}: {cited} (no heading with that anchor)")
    assert not broken, "\n".join(broken)


@pytest.mark.parametrize("doc", DOCS)
def test_every_relative_link_resolves(doc: str) -> None:
    source = ROOT / doc
    broken = []
    for target in links(source):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto: ...
            continue
        name, _, anchor = target.partition("#")
        path = (source.parent / name).resolve() if name else source
        if not path.exists():
            broken.append(f"{target} (no such file)")
        elif anchor and path.suffix == ".md" and anchor not in anchors(path):
            broken.append(f"{target} (no heading with that anchor)")
    assert not broken, f"{doc}: " + "; ".join(broken)


def test_the_anchor_rule_is_githubs() -> None:
    assert github_anchor("Epsilon") == "epsilon"
    assert github_anchor("Pipeline, after the reorganisation (2026-12-16)") == (
        "pipeline-after-the-reorganisation-2026-12-16"
    )
    assert github_anchor("Worked example: a C3D file as a lab exports it") == (
        "worked-example-a-c3d-file-as-a-lab-exports-it"
    )
    assert github_anchor("Trials (`trials`)") == "trials-trials"


def test_every_function_the_docs_name_exists() -> None:
    """Each `armocap.x.y` path in the docs (the method's equation table above all) resolves to a
    module attribute: a renamed or moved function cannot leave the table pointing at nothing."""
    import importlib

    named = set()
    for path in [ROOT / "README.md", ROOT / "config" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        named |= set(re.findall(r"`(armocap(?:\.[A-Za-z_][A-Za-z0-9_]*)+)`", path.read_text()))
    assert len(named) > 20
    missing = []
    for dotted in sorted(named):
        parts = dotted.split(".")
        for cut in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ModuleNotFoundError:
                continue
            try:
                for attr in parts[cut:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                missing.append(dotted)
            break
        else:
            missing.append(dotted)
    assert not missing, missing


def test_downloaded_recordings_are_ignored_and_the_shipped_trial_is_tracked() -> None:
    import shutil

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    shipped = subprocess.run(
        ["git", "ls-files", "data/raw"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    assert shipped, "the shipped trial is tracked under data/raw"
    probe = ["data/raw/a_download.c3d", "data/raw/ADL001/trial.csv", *shipped]
    ignored = subprocess.run(
        ["git", "check-ignore", "--no-index", *probe], cwd=ROOT, capture_output=True, text=True
    ).stdout.split()
    assert ignored == probe[:2]


def test_the_docs_name_the_markers_personalisation_needs_and_el_tip_as_optional() -> None:
    from armocap.names import JOINT_LANDMARKS

    needed = [m for names in JOINT_LANDMARKS.values() for m in names]
    assert "el_tip" not in needed  # the code: only the joints' landmarks are required
    for doc in ("docs/troubleshooting.md", "config/README.md"):
        text = (ROOT / doc).read_text()
        assert "(all six)" not in text, doc
        row = next(line for line in text.splitlines() if "el_tip` and any other marker are optional" in line)
        assert all(f"`{m}`" in row for m in needed), (doc, row)

"""Compare two pipeline runs' reproducible outputs byte for byte, and name what differs.

Usage: python benchmarks/compare_results.py RESULTS_A RESULTS_B [--ignore-column NAME ...]

The reproducible outputs of every trial (the same config and data must give them byte for byte):
``metrics/errors.tsv``, ``metrics/error_evolution.tsv``, ``marker_fit/trajectory.tsv``,
``baseline/ik_spline.tsv`` and every ``solves/**/trajectory.tsv``.  For a file that differs, the
columns whose cells differ are listed with the largest difference; ``--ignore-column`` compares
the tables with those columns left out (e.g. a column whose contract changed on purpose).
Exits 1 when any file differs (after the ignored columns), 0 otherwise.

``--objectives REL`` compares the solves instead (every ``stats.json`` of a marker fit or a
solve, the variants' included): the same status in both runs, and every objective value within
REL relative of the first run's; it prints the largest relative difference, the iteration
counts and the successes, and exits 1 on a status change or a larger difference.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

PATTERNS = (
    "*/metrics/errors.tsv",
    "*/metrics/error_evolution.tsv",
    "*/marker_fit/trajectory.tsv",
    "*/baseline/ik_spline.tsv",
    "*/solves/**/trajectory.tsv",
)


def reproducible_files(results: Path) -> list[Path]:
    return sorted(p.relative_to(results) for pattern in PATTERNS for p in results.glob(pattern))


def _table(path: Path, ignore: set[str]) -> tuple[list[str], list[list[str]]]:
    rows = [line.split("\t") for line in path.read_text().splitlines()]
    keep = [i for i, name in enumerate(rows[0]) if name not in ignore]
    return [rows[0][i] for i in keep], [[r[i] for i in keep] for r in rows[1:]]


def _number(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def differences(a: Path, b: Path, ignore: set[str]) -> list[str]:
    """How two tab-separated tables differ, per column (empty: equal)."""
    if a.read_bytes() == b.read_bytes():
        return []
    (head_a, rows_a), (head_b, rows_b) = _table(a, ignore), _table(b, ignore)
    if head_a != head_b:
        return [f"columns differ: {sorted(set(head_a) ^ set(head_b))}"]
    if len(rows_a) != len(rows_b):
        return [f"{len(rows_a)} rows against {len(rows_b)}"]
    out = []
    for j, name in enumerate(head_a):
        cells = [(ra[j], rb[j]) for ra, rb in zip(rows_a, rows_b) if ra[j] != rb[j]]
        if not cells:
            continue
        deltas = [
            abs(x - y)
            for x, y in ((_number(p), _number(q)) for p, q in cells)
            if x is not None and y is not None
        ]
        worst = f", largest difference {max(deltas):.3g}" if deltas else ""
        out.append(
            f"column {name}: {len(cells)} cells differ{worst} (e.g. {cells[0][0]!r} / {cells[0][1]!r})"
        )
    return out


def solve_stats(results: Path) -> dict[Path, dict]:
    """Every marker fit's and solve's stats.json under ``results``, by relative path."""
    import json

    found = [*results.glob("**/solves/**/stats.json"), *results.glob("**/marker_fit/stats.json")]
    return {p.relative_to(results): json.loads(p.read_text()) for p in sorted(found)}


def compare_objectives(a: Path, b: Path, rel_tol: float) -> int:
    """Statuses and objective values of two runs' solves (see the module docstring)."""
    sa, sb = solve_stats(a), solve_stats(b)
    failed = False
    for rel in sorted(set(sa) ^ set(sb)):
        print(f"only in {'the first' if rel in sa else 'the second'} run: {rel}")
        failed = True
    worst, where, changed = 0.0, None, 0
    iters = [0, 0]
    ok = [0, 0]
    for rel in sorted(set(sa) & set(sb)):
        x, y = sa[rel], sb[rel]
        iters[0] += int(x["iterations"])
        iters[1] += int(y["iterations"])
        ok[0] += x["status"] == "success"
        ok[1] += y["status"] == "success"
        if x["status"] != y["status"]:
            print(f"{rel}: status {x['status']} / {y['status']}")
            failed = True
        fa, fb = float(x["objective"]), float(y["objective"])
        d = abs(fa - fb) / max(abs(fa), 1e-300) if fa != fb else 0.0
        changed += fa != fb
        if d > worst:
            worst, where = d, rel
    n = len(set(sa) & set(sb))
    print(
        f"{n} solves: successes {ok[0]} / {ok[1]}, iterations {iters[0]} / {iters[1]}, "
        f"{changed} objective values differ, the largest by {worst:.3g} relative"
        + (f" ({where})" if where else "")
    )
    if worst > rel_tol:
        print(f"larger than {rel_tol:g}")
        failed = True
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path, help="the first run's results/ folder")
    ap.add_argument("b", type=Path, help="the second run's results/ folder")
    ap.add_argument("--ignore-column", action="append", default=[], help="a column to leave out")
    ap.add_argument(
        "--objectives", type=float, metavar="REL", help="compare the solves' statuses and objectives instead"
    )
    args = ap.parse_args(argv)
    if args.objectives is not None:
        return compare_objectives(args.a, args.b, args.objectives)
    files_a, files_b = reproducible_files(args.a), reproducible_files(args.b)
    if not files_a:
        sys.exit(f"no reproducible outputs under {args.a}")
    failed = False
    for rel in sorted(set(files_a) ^ set(files_b)):
        print(f"only in {'the first' if rel in files_a else 'the second'} run: {rel}")
        failed = True
    same = 0
    for rel in sorted(set(files_a) & set(files_b)):
        found = differences(args.a / rel, args.b / rel, set(args.ignore_column))
        if (args.a / rel).read_bytes() == (args.b / rel).read_bytes():
            same += 1
        elif not found:
            print(f"{rel}: equal once {', '.join(args.ignore_column)} is left out")
        else:
            failed = True
            print(f"{rel}:")
            for line in found:
                print(f"  {line}")
    print(f"{same} of {len(set(files_a) & set(files_b))} files byte-identical")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

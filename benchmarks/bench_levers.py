"""The solver levers over the paper's whole grid: successes, iterations, time per solve, answers.

Usage: python benchmarks/bench_levers.py [--cores 2] [--levers NAME,...] [--list]

Each lever is a config overlay (the ``LEVERS`` table below). For each one, a scratch copy of the
project runs ``snakemake -j<cores>`` on the shipped trial's paper grid (the 78 solves and the
marker fit; ``grid.ablation: null``, so no variant) with the overlay as an extra config file.
Printed per lever: the pipeline's wall time, the successes, the IPOPT iterations summed over
the grid, the median solve time (``solve_s``) and build time (``build_s``) per solve, and the
largest relative objective difference against the first lever's run together with the statuses
that changed. A lever is worth keeping only if no success is lost and the answers stay within
1e-6 relative (the performance work's contract). Wall times need an idle machine; the rest does not.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_pipeline import run, scratch

PAPER_GRID = {"grid": {"ablation": None}}
LEVERS: dict[str, dict[str, Any]] = {
    # what the pipeline did before the compiled stages and the ordering (issue 16's "today")
    "interpreted, automatic ordering": {
        "compile": {"enabled": False},
        "solver": {"ipopt": {"mumps_pivot_order": 7}},
    },
    "compiled, automatic ordering": {"solver": {"ipopt": {"mumps_pivot_order": 7}}},
    "compiled, AMF ordering (the default)": {},
    "+ no MUMPS scaling": {"solver": {"ipopt": {"mumps_permuting_scaling": 0, "mumps_scaling": 0}}},
    "+ adaptive barrier": {"solver": {"ipopt": {"mu_strategy": "adaptive"}}},
    "+ compile -O0": {"compile": {"flags": "-O0"}},
}


def grid_stats(results: Path) -> dict[str, dict[str, Any]]:
    """Every solve's stats.json of the paper grid, by its directory (objective/init/n<rate>)."""
    out = {}
    for p in sorted(results.glob("*/solves/*/*/*/stats.json")):
        out[str(p.parent.relative_to(results))] = json.loads(p.read_text())
    return out


def run_lever(overlay: dict[str, Any], cores: int) -> tuple[float, dict[str, dict[str, Any]]]:
    with tempfile.TemporaryDirectory(prefix="bench_levers_") as tmp:
        project = scratch(Path(tmp))
        extra = Path(tmp) / "lever.yaml"
        merged: dict[str, Any] = json.loads(json.dumps(PAPER_GRID))
        for key, value in overlay.items():
            merged[key] = {**merged.get(key, {}), **value} if isinstance(value, dict) else value
        extra.write_text(yaml.safe_dump(merged))
        wall = run(project, cores, "--configfile", str(extra))
        return wall, grid_stats(project / "results")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--levers", default=None, help="comma-separated names from --list (default: all)")
    ap.add_argument("--list", action="store_true", help="list the levers and their overlays")
    args = ap.parse_args()
    if args.list:
        for name, overlay in LEVERS.items():
            print(f"{name}: {overlay}")
        return
    names = list(LEVERS) if args.levers is None else [n.strip() for n in args.levers.split(",")]
    unknown = [n for n in names if n not in LEVERS]
    if unknown:
        sys.exit(f"unknown levers {unknown}; see --list")
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    reference: dict[str, dict[str, Any]] | None = None
    print(
        f"\n{'lever':40s} {'wall s':>7s} {'successes':>9s} {'iterations':>10s} {'solve s':>8s} "
        f"{'build s':>8s} {'max rel. objective diff.':>24s}  statuses changed"
    )
    for name in names:
        wall, stats = run_lever(LEVERS[name], args.cores)
        ok = sum(s["status"] == "success" for s in stats.values())
        iters = sum(int(s["iterations"]) for s in stats.values())
        solve = statistics.median(float(s["solve_s"]) for s in stats.values())
        build = statistics.median(float(s["build_s"]) for s in stats.values())
        worst, changed = 0.0, []
        if reference is None:
            reference = stats
        else:
            for key, s in stats.items():
                r = reference[key]
                if s["status"] != r["status"]:
                    changed.append(f"{key} {r['status']}->{s['status']}")
                a, b = float(r["objective"]), float(s["objective"])
                if a != b:
                    worst = max(worst, abs(a - b) / max(abs(a), 1e-300))
        print(
            f"{name:40s} {wall:7.1f} {ok:>5d}/{len(stats):<3d} {iters:10d} {solve:8.3f} {build:8.3f} "
            f"{worst:24.3g}  {', '.join(changed) or '-'}",
            flush=True,
        )


if __name__ == "__main__":
    main()

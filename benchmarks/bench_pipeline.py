"""Benchmark the whole default pipeline: wall time from clean, the no-op rerun, and where time goes.

Usage: python benchmarks/bench_pipeline.py [--runs 3] [--cores 2] [--paper-grid]
       [--long SECONDS [--horizon MAX_NODES,OVERLAP]]

For each run: a scratch copy of the project, `snakemake -j<cores>` from clean (timed), then the
same command again with nothing to do (timed).  ``--paper-grid`` runs the paper's grid alone
(``grid.ablation: null``); ``--long`` replaces the shipped trial by a synthetic recording of
SECONDS s (``python -m armocap.synth``, 2 movement cycles per second, 100 Hz, window from 0.2 s)
and runs its whole 78-solve grid (the paper's, no ablation) with ``ocp.horizon`` MAX_NODES,OVERLAP
(default 200,40; ``none`` for one horizon): the windows' jobs are counted with the solves.  Then the per-job records that every rule writes
(results/**/benchmarks/*.tsv) are summed per rule, and the solver's own time (build + solve, from
each stats.json) is set against each solve job's wall time: the rest is process start-up, imports
and file I/O.  Prints medians over the runs and the machine it ran on.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ITEMS = ("Snakefile", "workflow", "config", "report", "profiles", "data")


def scratch(dest: Path) -> Path:
    for item in ITEMS:
        src = ROOT / item
        (shutil.copytree if src.is_dir() else shutil.copy2)(src, dest / item)
    return dest


def run(project: Path, cores: int, *extra: str) -> float:
    """Wall time (s) of ``snakemake -j<cores> [extra...]`` in ``project``, threads pinned to one."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "snakemake", f"-j{cores}", *extra],
        cwd=project,
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"snakemake {' '.join(extra)} failed:\n{done.stderr[-3000:]}")
    return wall


def breakdown(project: Path) -> dict[str, float]:
    per_rule: dict[str, float] = defaultdict(float)
    for f in (project / "results").rglob("benchmarks/**/*.tsv"):
        rel = f.relative_to(project / "results")
        rule = "solve" if "solves" in rel.parts else f.stem
        lines = f.read_text().splitlines()
        per_rule[rule] += float(lines[1].split("\t")[0])
    solver = 0.0
    for s in (project / "results").rglob("solves/**/stats.json"):
        d = json.loads(s.read_text())
        if "cuts" in d:  # a stitched solve: its times are its windows', counted with them
            continue
        solver += d["build_s"] + d["solve_s"]
    per_rule["solve: solver (build + solve)"] = solver
    per_rule["solve: start-up, imports, I/O"] = per_rule["solve"] - solver
    return dict(per_rule)


def configure(project: Path, args: argparse.Namespace) -> None:
    """The run's config: the shipped one, or the paper's grid alone, or a long synthetic trial."""
    import yaml

    if not (args.paper_grid or args.long):
        return
    path = project / "config" / "config.yaml"
    config = yaml.safe_load(path.read_text())
    config.setdefault("grid", {})["ablation"] = None
    if args.long:
        raw = project / "data" / "raw"
        csv, truth = raw / "long.csv", raw / "long.truth.tsv"
        subprocess.run(
            [sys.executable, "-m", "armocap.synth", "--csv", str(csv), "--truth", str(truth),
             "--move-duration", f"{args.long:g}", "--cycles", str(round(2 * args.long))],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        entry = dict(config["trials"]["steering"])
        entry.pop("task", None)  # a back-and-forth movement: no wheel
        entry.update(
            file="data/raw/long.csv",
            truth="data/raw/long.truth.tsv",
            window=[0.20, round(0.19 + args.long, 6)],
        )
        config["trials"] = {"long": entry}
        if args.horizon != "none":
            max_nodes, overlap = (int(v) for v in args.horizon.split(","))
            config.setdefault("ocp", {})["horizon"] = {"max_nodes": max_nodes, "overlap": overlap}
    path.write_text(yaml.safe_dump(config, sort_keys=False))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--paper-grid", action="store_true", help="the paper's grid alone (grid.ablation: null)")
    ap.add_argument(
        "--long", type=float, default=None, help="a synthetic recording of this many seconds instead"
    )
    ap.add_argument("--horizon", default="200,40", help="with --long: ocp.horizon MAX_NODES,OVERLAP, or none")
    args = ap.parse_args()
    print(f"machine: {platform.platform()}, {os.cpu_count()} CPUs, Python {platform.python_version()}")
    what = "the default pipeline"
    if args.long:
        what = f"a {args.long:g} s synthetic recording's paper grid, ocp.horizon {args.horizon}"
    elif args.paper_grid:
        what = "the paper's grid alone (grid.ablation: null)"
    print(f"runs: {what}")
    full, noop, parts = [], [], defaultdict(list)
    idle = []
    for i in range(args.runs):
        load_before = os.getloadavg()[0]
        with tempfile.TemporaryDirectory() as tmp:
            project = scratch(Path(tmp))
            configure(project, args)
            full.append(run(project, args.cores))
            noop.append(run(project, args.cores))
            split = breakdown(project)
            for k, v in split.items():
                parts[k].append(v)
            jobs = sum(v for k, v in split.items() if ":" not in k)
            idle.append(args.cores * full[-1] - jobs)
        print(
            f"run {i + 1}: whole pipeline {full[-1]:.1f} s, no-op rerun {noop[-1]:.1f} s "
            f"(load average before: {load_before:.2f})",
            flush=True,
        )
    print(
        f"\nmedian over {args.runs} runs: whole pipeline {statistics.median(full):.1f} s "
        f"(targets: default <= 90 s, the paper's grid alone <= 45 s, a 10 s recording <= 15 min), "
        f"no-op rerun {statistics.median(noop):.1f} s (target <= 2 s)"
    )
    print("\njob wall time summed per rule (s, median over runs; 2 jobs run at once):")
    for k in sorted(parts, key=lambda k: -statistics.median(parts[k])):
        print(f"  {k:34s} {statistics.median(parts[k]):8.1f}")
    print(
        f"  {'cores x wall - all jobs':34s} {statistics.median(idle):8.1f}"
        "   (Snakemake's own work: DAG, scheduling, metadata; and cores left idle)"
    )


if __name__ == "__main__":
    main()

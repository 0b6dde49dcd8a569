"""Helpers for end-to-end tests: a scratch copy of the project and a Snakemake runner."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
REALDATA = ROOT.parent / "shared" / "realdata"
"""Public recordings beside the checkout (CI has them there); never copied into the repository."""
PROJECT_ITEMS = ("Snakefile", "workflow", "config", "report", "profiles", "data")


def scratch_project(dest: Path) -> Path:
    """Copy what the workflow needs (not results/ or .snakemake/) into ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for item in PROJECT_ITEMS:
        src = ROOT / item
        if src.is_dir():
            shutil.copytree(src, dest / item, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, dest / item)
    return dest


def edit_config(project: Path, edit) -> None:
    """Load config/config.yaml of ``project``, apply ``edit(config)``, write it back."""
    path = project / "config" / "config.yaml"
    config = yaml.safe_load(path.read_text())
    edit(config)
    path.write_text(yaml.safe_dump(config, sort_keys=False))


QUICK_CHECKS = {"seed": 0, "duration": 1.0, "h": 0.01}
"""mechanics_checks of a test run: a second of simulation, enough to check the integrator."""


def min_torque_change_grid(config: dict, rates: list[int]) -> None:
    """``config``'s grid reduced to min. torque change from the linear guess at ``rates``, no
    ablation, with the quick mechanics checks: the end-to-end tests' small run."""
    config["grid"] = {
        "objectives": ["min_torque_change"],
        "inits": ["linear"],
        "rates": rates,
        "ablation": None,
    }
    config["mechanics_checks"] = dict(QUICK_CHECKS)


def snakemake_env() -> dict[str, str]:
    """The environment of a pipeline run: numerical libraries pinned to one thread."""
    return {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def snakemake(project: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """Run Snakemake (this interpreter's) in ``project``; returns the completed process."""
    env = snakemake_env()
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args],
        cwd=project,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def result_files(project: Path) -> list[Path]:
    """Every file under results/ (logs and benchmarks included)."""
    base = project / "results"
    return sorted(p for p in base.rglob("*") if p.is_file()) if base.exists() else []


def reproducible_outputs(project: Path, n_solves: int) -> dict[str, bytes]:
    """The files that the same config and data must give byte for byte, wherever they run: the
    grid table, the per-node errors, the marker fit's and every solve's trajectory (``n_solves``
    of them, checked) and the baseline (stats.json and timings.tsv hold wall-clock times)."""
    res = project / "results" / "steering"
    files = [
        res / "metrics" / "errors.tsv",
        res / "metrics" / "error_evolution.tsv",
        res / "marker_fit" / "trajectory.tsv",
        res / "baseline" / "ik_spline.tsv",
        *sorted((res / "solves").rglob("trajectory.tsv")),
    ]
    assert len(files) == 4 + n_solves
    return {str(p.relative_to(project)): p.read_bytes() for p in files}


def real_recordings(*paths: Path) -> None:
    """Every one of ``paths`` must exist: where ``CI`` is set a missing one fails the test,
    elsewhere it skips."""
    import pytest

    for path in paths:
        if not path.is_file():
            if os.environ.get("CI"):
                pytest.fail(f"the real recording {path} is missing (CI must have ../shared/realdata)")
            pytest.skip(f"the real recording {path} is not here")


def ue_adl_drinking(**changes):
    """The UE ADL drinking example's trial on ../shared's ADL001 recordings, cleanable without
    its calibration stage (the static trial's personalisation, the shoulder labels' centroid),
    with ``changes`` to its entry: (its TrialConfig, the validated config). Skips, or fails
    under CI, where the recordings are missing."""
    from armocap.config import SCHEMA_PATH, TrialConfig, validate_config

    data = REALDATA / "ue_adldatabase"
    real_recordings(data / "ADL001DR1.csv", data / "ADL001_static.csv")
    cfg = yaml.safe_load((ROOT / "config" / "examples" / "ue_adl_drinking.yaml").read_text())
    entry = cfg["trials"]["ue_adl_drinking"]
    entry["file"], entry["static"]["file"] = str(data / "ADL001DR1.csv"), str(data / "ADL001_static.csv")
    entry.pop("calibration", None)
    entry["personalise"] = {"from": "static"}
    entry["shoulder"] = {**entry["shoulder"], "centre": "centroid"}
    entry.update(changes)
    done = validate_config(cfg, SCHEMA_PATH)
    return TrialConfig.from_dict("ue_adl_drinking", done["trials"]["ue_adl_drinking"], ROOT), done

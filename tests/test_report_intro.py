"""The report's introduction names the run's config files and describes each trial's shoulder."""

from __future__ import annotations

import jinja2
import yaml
from docutils.core import publish_parts

from armocap.config import shoulder_text
from workflow_util import ROOT, scratch_project, snakemake


def render(config: dict) -> str:
    class Snakemake:
        pass

    Snakemake.config = config
    text = jinja2.Template((ROOT / "report" / "workflow.rst").read_text()).render(snakemake=Snakemake)
    return publish_parts(text, writer="html")["html_body"]


def test_the_shoulder_in_words() -> None:
    assert (
        shoulder_text(["RSHO", "RACR"]) == "fixed in space: the centroid of RSHO, RACR (the paper's shoulder)"
    )
    moving = {"labels": ["A", "B", "C"], "mode": "moving", "centre": "sphere_fit", "frame": "cluster"}
    assert (
        shoulder_text(moving)
        == "moving: it follows a sphere fit of the elbow centre in the cluster frame of A, B, C, frame by frame"
    )
    calibrated = {"labels": ["A"], "mode": "moving", "centre": "calibrated"}
    assert shoulder_text(calibrated).startswith("moving: it follows the calibration stage's centre")


def test_the_introduction_names_the_config_files_and_each_shoulder() -> None:
    intro = {
        "config_files": ["config/examples/ue_adl_drinking.yaml"],
        "shoulders": {"adl": shoulder_text({"labels": ["RSHO"], "mode": "moving", "centre": "centroid"})},
    }
    html = render({"trials": {}, "report_intro": intro})
    assert "config/examples/ue_adl_drinking.yaml" in html and "config/config.yaml" not in html
    assert "moving: it follows the centroid of RSHO, frame by frame" in html
    assert "shoulder fixed in space" not in html
    plain = render({"trials": {}})  # snakemake --report run by hand: no claim about the files
    assert "config/config.yaml" not in plain and "shoulder fixed in space" not in plain


def test_the_run_knows_its_config_files(tmp_path) -> None:
    """A replaced config: the workflow's config/config.yaml is not among the files (seen in the
    config error, which names them)."""
    project = scratch_project(tmp_path / "p")
    bad = tmp_path / "mine.yaml"
    bad.write_text(yaml.safe_dump({"trials": {"s": {"window": [0, 1]}}}))
    replaced = snakemake(project, "-n", "--replace-workflow-config", "--configfile", str(bad))
    extended = snakemake(project, "-n", "--configfile", str(bad))
    assert f"file '{bad}'" in replaced.stdout + replaced.stderr, replaced.stdout + replaced.stderr
    assert f"file 'config/config.yaml, {bad}'" in extended.stdout + extended.stderr, extended.stdout

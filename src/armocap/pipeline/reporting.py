"""Build the HTML report with Snakemake's own machinery (``snakemake --report``), from a job.

The report job runs ``snakemake --report`` in a child process with the run's effective config
written to a temporary YAML file (replacing the workflow's ``configfile``, not extending it), so
trials added with ``--configfile`` or ``--config`` appear in the report, and a run with
``--replace-workflow-config`` gets a report of its own trials only.  The library does not import Snakemake; it starts it as a program.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from armocap.errors import ArmocapError
from armocap.files import atomic_path

CONFIG_FILES_ENV = "ARMOCAP_CONFIG_FILES"
"""The environment variable that hands the run's config files (JSON list) to the report's child
Snakemake, whose own config file is the temporary copy; the report's introduction names them."""


def build_report(
    snakefile: str | os.PathLike[str],
    config: Mapping[str, Any],
    output: str | os.PathLike[str],
    config_files: list[str] | None = None,
) -> str:
    """Write the self-contained HTML report to ``output`` (atomically); returns Snakemake's output.

    ``config_files``: the config files (and ``--config``) the run used, named in the introduction.
    """
    snakefile = Path(snakefile).resolve()
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as fh:
        yaml.safe_dump(dict(config), fh, sort_keys=False)
        cfg = fh.name
    try:
        with atomic_path(output, suffix=".html") as tmp:
            cmd = [
                sys.executable,
                "-m",
                "snakemake",
                "--snakefile",
                str(snakefile),
                "--configfile",
                cfg,
                # the run's config is complete: it must not be merged into config/config.yaml
                # again, or a run with --replace-workflow-config would get the shipped trial back
                "--replace-workflow-config",
                "--report",
                str(Path(tmp).resolve()),
                "--nolock",
                "--workflow-profile",
                "none",
                "all",
            ]
            env = {k: v for k, v in os.environ.items() if k != "SNAKEMAKE_PROFILE"}
            if config_files is not None:
                env[CONFIG_FILES_ENV] = json.dumps(list(config_files))
            done = subprocess.run(cmd, cwd=snakefile.parent, capture_output=True, text=True, env=env)
            if done.returncode != 0:
                raise ArmocapError(f"snakemake --report failed:\n{done.stderr[-3000:]}", file=str(output))
        return (
            (done.stdout + done.stderr).strip().splitlines()[-1]
            if (done.stdout + done.stderr).strip()
            else ""
        )
    finally:
        os.unlink(cfg)

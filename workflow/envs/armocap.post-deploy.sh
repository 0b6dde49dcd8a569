#!/usr/bin/env bash
# Snakemake runs this inside the new conda environment (see armocap.yaml): install the project's
# own library from this checkout, without touching the packages conda resolved.
set -euo pipefail
project="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
python -m pip install --no-deps --no-build-isolation --editable "$project"

# Helpers: config validation and look-ups, wildcard constraints, final targets. No rules here.
import re
from pathlib import Path

from snakemake.exceptions import WorkflowError

from armocap.config import merged_cleaning, validate_config
from armocap.errors import ConfigError
from armocap.provenance import code_hash

try:
    validate_config(config, "config/schema.yaml", file="config/config.yaml (with any --configfile)")
except ConfigError as exc:
    raise WorkflowError(f"invalid configuration: {exc}") from None

TRIALS = sorted(config["trials"])
SYNTHETIC_FILES = {"data/raw/steering_quarter_turn.csv"}  # rule synthetic_trial can make these


wildcard_constraints:
    trial="|".join(map(re.escape, TRIALS)),


def trial_entry(trial):
    """The trial's own config entry (defaults filled in): the only config a trial's rules see."""
    return config["trials"][trial]


def trial_cleaning(trial):
    """Global cleaning settings with the trial's overrides."""
    return merged_cleaning(config["cleaning"], config["trials"][trial])


def raw_file(wildcards):
    """The trial's recording; a missing file stops here, naming the trial, file and field."""
    path = Path(config["trials"][wildcards.trial]["file"])
    if not path.exists() and path.as_posix() not in SYNTHETIC_FILES:
        raise WorkflowError(
            f"trial '{wildcards.trial}', file '{path}', field 'trials.{wildcards.trial}.file': "
            "the recording does not exist (paths are relative to the project root)"
        )
    return str(path)


def final_targets():
    targets = []
    for t in TRIALS:
        targets += [
            f"results/{t}/markers_clean.tsv",
            f"results/{t}/sta_distances.tsv",
            f"results/{t}/model.json",
            f"results/{t}/ik.tsv",
            f"results/{t}/checks/mechanics.json",
            *(f"results/{t}/checks/{name}.png" for name in ("energy", "momentum", "constraints", "convergence")),
        ]
    return targets

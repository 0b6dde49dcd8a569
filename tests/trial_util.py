"""The shipped trial's pipeline inputs made by the library, for tests that solve it directly."""

from __future__ import annotations

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def write_shipped_inputs(directory: Path, *, task: bool = False) -> Path:
    """The shipped trial cleaned, personalised and its IK solved as the rules clean, personalise
    and ik do: ``markers_clean.tsv``, ``model.json`` and ``ik.tsv`` (and, with ``task``, the
    wheel's ``task.json``) written to ``directory``, which is returned."""
    from armocap.config import CleaningSettings, TrialConfig, load_config
    from armocap.files import write_tsv_atomic
    from armocap.io.tables import measured_marker_array
    from armocap.mechanics.dnsm import build_mechanics
    from armocap.mechanics.ik import solve_ik
    from armocap.mechanics.tables import ik_table
    from armocap.model.personalise import personalise
    from armocap.preprocess.cleaning import clean_trial
    from armocap.preprocess.task import task_record

    cfg = load_config(ROOT / "config" / "config.yaml")
    trial = TrialConfig.from_dict("steering", cfg["trials"]["steering"], ROOT)
    clean, _ = clean_trial(trial, CleaningSettings.from_dict(cfg["cleaning"]))
    model = personalise(clean, trial)
    write_tsv_atomic(directory / "markers_clean.tsv", clean)
    model.to_json(directory / "model.json")
    if task:
        (directory / "task.json").write_text(json.dumps({"task": task_record(trial, clean)}))
    mech = build_mechanics(model, 0.01)
    markers = measured_marker_array(clean, fit_filled=False, names=mech.marker_names)
    ik = solve_ik(mech, markers, q_start=model.q0)
    write_tsv_atomic(directory / "ik.tsv", ik_table(clean["t"], ik, mech.marker_names))
    return directory

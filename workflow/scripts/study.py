"""Rule study: one row per trial (study.tsv), error against rate across trials (study_rates.tsv), a figure."""

import json
from pathlib import Path

import pandas as pd

from armocap.analysis.study_table import STUDY_COLUMNS, study_rates, study_row
from armocap.files import write_tsv_atomic
from armocap.pipeline.logs import step_log
from armocap.plots.study import plot_study
from armocap.plots.style import save_figure

sm = snakemake

with step_log(sm.log[0], "study") as log:
    rows, errors = [], []
    refs = dict(zip(sm.params.with_reference, sm.input.references, strict=True))
    for i, name in enumerate(sm.params.trials):
        err = pd.read_csv(sm.input.errors[i], sep="\t")
        errors.append(err)
        rows.append(
            study_row(
                name,
                sm.params.subjects.get(name, ""),
                sm.params.entries[name],
                pd.read_csv(sm.input.ik[i], sep="\t"),
                pd.read_csv(sm.input.marker_fit[i], sep="\t"),
                json.loads(Path(sm.input.marker_fit_stats[i]).read_text()),
                err,
                pd.read_csv(refs[name], sep="\t") if name in refs else None,
                tuple(sm.params.truth_solve),
            )
        )
    study = pd.DataFrame(rows, columns=list(STUDY_COLUMNS))
    rates = study_rates(pd.concat(errors, ignore_index=True))
    write_tsv_atomic(sm.output.table, study)
    write_tsv_atomic(sm.output.rates, rates)
    save_figure(plot_study(study, rates), sm.output.png)
    log.info(
        "%d trials of %d subjects; marker fit RMS median %.2f mm; %d of %d solves succeeded",
        len(study),
        study["subject"].replace("", pd.NA).nunique(),
        study["marker_fit_rms_mm"].median(),
        study["solves_success"].sum(),
        study["solves"].sum(),
    )

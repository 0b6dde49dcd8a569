"""Rule ablation: what each lever (task contact, marker weights, marker set) changes in the errors."""

import pandas as pd

from armocap.analysis.ablation import ablation_findings, ablation_table
from armocap.errors import ArmocapError, DataError
from armocap.files import write_tsv_atomic
from armocap.pipeline.logs import step_log
from armocap.plots.ablation import plot_ablation
from armocap.plots.style import save_figure

sm = snakemake

with step_log(sm.log[0], f"ablation {sm.params.trial}") as log:
    trial = str(sm.params.trial)
    try:
        errors = pd.read_csv(sm.input.errors, sep="\t")
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read the errors table: {exc}", trial=trial, file=sm.input.errors) from exc
    errors = errors[errors["trial"].astype(str) == trial] if "trial" in errors.columns else errors
    variants = {str(name): dict(spec) for name, spec in dict(sm.params.variants).items()}
    try:
        table = ablation_table(
            errors, variants, objectives=list(sm.params.objectives), inits=list(sm.params.inits)
        )
        findings = ablation_findings(table)
        figure = plot_ablation(table, trial=trial)
    except ArmocapError as exc:
        raise exc.with_context(trial=trial, file=sm.input.errors) from exc
    missing = [name for name in variants if name not in set(table["variant"])]
    if missing:
        log.info("variants without solves in errors.tsv (not planned for this trial): %s", ", ".join(missing))
    write_tsv_atomic(sm.output.table, table)
    write_tsv_atomic(sm.output.findings, findings)
    save_figure(figure, sm.output.figure, sm.output.figure_svg)
    for r in findings.itertuples():
        log.info("[%s] %s: %s", r.verdict, r.claim, r.this_run)

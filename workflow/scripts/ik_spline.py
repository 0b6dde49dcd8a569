"""Rule ik_spline: the interpolation baseline (IK poses at the included nodes, cubic spline)."""

from armocap.analysis.metrics import baseline_table
from armocap.files import write_tsv_atomic
from armocap.ocp.steps import load_trial_data
from armocap.pipeline.logs import step_log

sm = snakemake

with step_log(sm.log[0], f"ik_spline {sm.params.trial}") as log:
    data = load_trial_data(
        sm.input.model, sm.input.clean, sm.input.ik, sm.params.trial, fit_filled=sm.params.fit_filled
    )
    table = baseline_table(
        data.mech, data.model.q0, data.ik_q, data.times, data.mbar, sm.params.rates, data.shoulder
    )
    log.info("baseline for rates %s: %d rows", sm.params.rates, len(table))
    write_tsv_atomic(sm.output.table, table)

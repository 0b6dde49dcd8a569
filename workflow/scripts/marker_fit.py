"""Rule marker_fit: the full-rate marker fit (paper 3.2.1) and the epsilon it implies."""

from armocap.files import write_columns_atomic, write_json_atomic
from armocap.ocp.solver import OCPSettings, SolverSettings, summary_line
from armocap.ocp.steps import load_trial_data, marker_fit_step
from armocap.pipeline.logs import step_log

sm = snakemake

with step_log(sm.log[0], f"marker_fit {sm.params.trial}") as log:
    data = load_trial_data(
        sm.input.model,
        sm.input.clean,
        sm.input.ik,
        sm.params.trial,
        fit_filled=sm.params.fit_filled,
        summary=sm.input.summary,
    )
    table, stats, result = marker_fit_step(
        data,
        settings=OCPSettings.from_dict(sm.params.ocp),
        solver=SolverSettings.from_dict(sm.params.solver),
        trial=sm.params.trial,
    )
    log.info(summary_line(result))
    log.info(
        "epsilon = %.6g m^2 (marker fit residual sum x (1 + %.3g); the paper had %.4g m^2)",
        stats["epsilon"],
        stats["epsilon_slack"],
        stats["paper_epsilon"],
    )
    write_columns_atomic(sm.output.trajectory, table)
    write_json_atomic(sm.output.stats, stats)

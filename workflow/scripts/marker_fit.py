"""Rule marker_fit (and marker_fit_variant): the full-rate marker fit (paper 3.2.1) and the
epsilon it implies, under the variant's levers."""

from armocap.files import write_columns_atomic, write_json_atomic
from armocap.ocp.levers import Levers
from armocap.ocp.solver import OCPSettings, SolverSettings, summary_line
from armocap.ocp.steps import marker_fit_step, rule_trial_data
from armocap.pipeline.logs import step_log

sm = snakemake
levers = Levers.from_dict(sm.params.levers)
variant = getattr(sm.wildcards, "variant", "base")

with step_log(sm.log[0], f"marker_fit {sm.params.trial} {variant}") as log:
    data = rule_trial_data(sm.input, sm.params, levers)
    table, stats, result = marker_fit_step(
        data,
        settings=OCPSettings.from_dict(sm.params.ocp),
        solver=SolverSettings.from_dict(sm.params.solver),
        trial=sm.params.trial,
        levers=levers,
        custom_weights=sm.params.custom_weights,
    )
    if "sta_fit" in stats:
        fit = stats["sta_fit"]
        log.info("sta weights from a uniform fit (%s, %d iterations):", fit["status"], fit["iterations"])
        for name, sd in fit["residual_sd_mm"].items():
            if sd is not None:
                log.info("  %s: residual SD %.2f mm, weight %.3f", name, sd, stats["marker_weights"][name])
    log.info(summary_line(result))
    log.info(
        "epsilon = %.6g m^2 (marker fit residual sum x (1 + %.3g); the paper had %.4g m^2)",
        stats["epsilon"],
        stats["epsilon_slack"],
        stats["paper_epsilon"],
    )
    write_columns_atomic(sm.output.trajectory, table)
    write_json_atomic(sm.output.stats, stats)

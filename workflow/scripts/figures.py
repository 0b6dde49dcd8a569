"""Rule figures: Figs. 4-6, the solver effort, the findings table and the torque smoothness table."""

from armocap.analysis.findings import trial_data_text
from armocap.pipeline.logs import step_log
from armocap.plots.make import make_figures
from armocap.plots.plan import GRID_FIGURES, solve_keys

sm = snakemake

with step_log(sm.log[0], f"figures {sm.params.trial}") as log:
    findings = make_figures(
        trial=sm.params.trial,
        errors_path=sm.input.errors,
        evolution_path=sm.input.evolution,
        timings_path=sm.input.timings,
        marker_fit_stats_path=sm.input.marker_fit_stats,
        marker_fit_path=sm.input.marker_fit,
        trajectories=solve_keys(sm.input.trajectories),
        rates=sm.params.rates,
        out={name: (sm.output[name], sm.output[f"{name}_svg"]) for name in GRID_FIGURES},
        findings_path=sm.output.findings,
        smoothness_path=sm.output.smoothness,
        trial_data=trial_data_text(sm.params.data),
    )
    for r in findings.itertuples():
        log.info("[%s] %s: %s", r.verdict, r.claim, r.this_run)

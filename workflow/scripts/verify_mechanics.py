"""Rule verify_mechanics: free motion, gravity and step-size study of the model -> checks/."""

from armocap.files import write_json_atomic, write_tsv_atomic
from armocap.mechanics.moving_base import run_moving_base_checks
from armocap.mechanics.tables import energy_momentum_table, model_summary_table
from armocap.mechanics.verification import run_checks
from armocap.model.arm import ArmModel
from armocap.pipeline.logs import step_log
from armocap.plots.checks import (
    plot_constraints,
    plot_convergence,
    plot_energy,
    plot_momentum,
    plot_moving_base,
)
from armocap.plots.style import save_figure
from armocap.provenance import git_commit, versions

sm = snakemake
out = sm.output

with step_log(sm.log[0], f"verify_mechanics {sm.params.trial}") as log:
    model = ArmModel.from_json(sm.input.model)
    checks = run_checks(model, seed=sm.params.seed, h=sm.params.h, duration=sm.params.duration)
    summary = {**checks.summary, "trial": sm.params.trial, "versions": versions(), "commit": git_commit()}
    for note in summary.get("retries", []):
        log.warning("%s", note)
    for key in (
        "max_constraint_violation",
        "energy_error_range_free",
        "energy_error_range_gravity",
        "angular_momentum_drift_free",
        "observed_order",
        "max_del_residual",
    ):
        log.info("%s: %.3e", key, summary[key])
    series = energy_momentum_table(checks)
    write_tsv_atomic(out.free, checks.free)
    write_tsv_atomic(out.gravity, checks.gravity)
    write_tsv_atomic(out.series, series)
    write_tsv_atomic(out.convergence, checks.convergence)
    write_tsv_atomic(out.model_summary, model_summary_table(model))
    write_json_atomic(out.summary, summary)
    trial = sm.params.trial
    save_figure(plot_energy(series, trial), out.energy_png, out.energy_svg)
    save_figure(plot_momentum(series, trial), out.momentum_png, out.momentum_svg)
    save_figure(plot_constraints(series, trial), out.constraints_png, out.constraints_svg)
    save_figure(plot_convergence(checks.convergence, trial), out.convergence_png, out.convergence_svg)
    # the moving shoulder's exact checks, on every arm (a fixed one's model is its special case)
    moving = run_moving_base_checks(model, seed=sm.params.seed, h=sm.params.h)
    moving_summary = {**moving.summary, "trial": trial, "versions": versions(), "commit": git_commit()}
    for case in ("galilean", "equivalence"):
        log.info(
            "moving base, %s: torques differ from the fixed shoulder's by %.2e N m (of %.3g N m)",
            case,
            moving.summary[case]["max_torque_difference_Nm"],
            moving.summary[case]["max_torque_Nm"],
        )
    balance = moving.summary["energy_balance"]
    log.info(
        "moving base, energy balance: error %.2e J at h, %.2e J at h/2 (order %.2f), base work up to %.3g J",
        balance["max_balance_error_J"],
        balance["max_balance_error_half_h_J"],
        balance["observed_order"],
        balance["max_base_work_J"],
    )
    if not moving.summary["all_passed"]:
        log.warning("moving-base checks failed: %s", moving.summary["passed"])
    write_tsv_atomic(out.moving_series, moving.series)
    write_json_atomic(out.moving_summary, moving_summary)
    save_figure(plot_moving_base(moving.series, moving.summary, trial), out.moving_png, out.moving_svg)

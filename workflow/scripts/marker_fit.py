"""Rule marker_fit (and marker_fit_variant): the full-rate marker fit (paper 3.2.1) and the
epsilon it implies, under the variant's levers.

The same script fits a window of a windowed horizon (rules marker_fit_window,
marker_fit_variant_window: the ``window`` wildcard) and, for a windowed trial, the marker fit
itself stitches its windows (docs/method.md#windowed-horizons)."""

import json
from pathlib import Path

from armocap.files import write_columns_atomic, write_json_atomic
from armocap.ocp.horizon import HorizonSettings, check_windows, read_windows
from armocap.ocp.levers import Levers
from armocap.ocp.solver import OCPSettings, SolverSettings, summary_line
from armocap.ocp.steps import marker_fit_step, rule_trial_data
from armocap.ocp.windowed import read_window_part, stitch_marker_fit, window_data, window_outputs
from armocap.pipeline.logs import step_log

sm = snakemake
levers = Levers.from_dict(sm.params.levers)
variant = getattr(sm.wildcards, "variant", "base")
window = getattr(sm.wildcards, "window", None)
trial = sm.params.trial
ocp = OCPSettings.from_dict(sm.params.ocp)
solver = SolverSettings.from_dict(sm.params.solver)
horizon = HorizonSettings.from_config(sm.params.ocp.get("horizon"))

with step_log(
    sm.log[0], f"marker_fit {trial} {variant}" + ("" if window is None else f" window {window}")
) as log:
    data = rule_trial_data(sm.input, sm.params, levers)
    horizons = getattr(sm.input, "horizons", [])
    horizons = [horizons] if isinstance(horizons, str) else list(horizons)
    windows = read_windows(horizons[0], trial=trial) if horizons else None
    if windows is not None:
        check_windows(windows, data.n_steps, trial=trial, file=horizons[0])
    if window is None and windows is not None and len(windows) > 1:  # stitch the windows
        parts = [
            read_window_part(t, json.loads(Path(s).read_text()), wi, trial=trial)
            for t, s, wi in zip(sm.input.window_trajectories, sm.input.window_stats, windows)
        ]
        table, stats, result = stitch_marker_fit(
            data, parts, settings=ocp, solver=solver, horizon=horizon, trial=trial
        )
        for cut in stats["cuts"]:
            log.info("cut at node %d (t = %.3f s): joint centres jump %.3f mm", cut["node"], cut["t"],
                     cut["joint_centre_jump_mm"])  # fmt: skip
    else:
        if window is not None:
            this = windows[int(window)]
            data = window_data(data, this)
            log.info("window %d: trial nodes %d..%d (keeps %d..%d), %s start", this.index, this.start,
                     this.end, this.keep_start, this.keep_end - 1, data.start)  # fmt: skip
        table, stats, result = marker_fit_step(
            data,
            settings=ocp,
            solver=solver,
            trial=trial,
            levers=levers,
            custom_weights=sm.params.custom_weights,
        )
        if "sta_fit" in stats:
            fit = stats["sta_fit"]
            log.info("sta weights from a uniform fit (%s, %d iterations):", fit["status"], fit["iterations"])
            for name, sd in fit["residual_sd_mm"].items():
                if sd is not None:
                    log.info(
                        "  %s: residual SD %.2f mm, weight %.3f", name, sd, stats["marker_weights"][name]
                    )
        if window is not None:
            table, stats = window_outputs(table, stats, result, windows[int(window)], horizon)
    log.info(summary_line(result))
    log.info(
        "epsilon = %.6g m^2 (marker fit residual sum x (1 + %.3g); the paper had %.4g m^2)",
        stats["epsilon"],
        stats["epsilon_slack"],
        stats["paper_epsilon"],
    )
    write_columns_atomic(sm.output.trajectory, table)
    write_json_atomic(sm.output.stats, stats)

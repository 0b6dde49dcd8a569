"""Rule solve (and solve_variant): one DMOCC solve of the objective x initial guess x rate grid.

The same script runs a window of a windowed horizon (rules solve_window, solve_variant_window:
the ``window`` wildcard) and, for a windowed trial, the solve itself stitches its windows
(docs/method.md#windowed-horizons)."""

import json
from pathlib import Path

from armocap.errors import DataError
from armocap.files import write_columns_atomic, write_json_atomic
from armocap.keys import SolveKey
from armocap.ocp.horizon import HorizonSettings, check_windows, read_windows
from armocap.ocp.levers import Levers
from armocap.ocp.solver import OCPSettings, SolverSettings, summary_line
from armocap.ocp.steps import marker_fit_weights, read_marker_fit, rule_trial_data, solve_step
from armocap.ocp.windowed import read_window_part, stitch_solve, window_data, window_outputs
from armocap.pipeline.logs import step_log

sm = snakemake
key = SolveKey.from_wildcards(sm.wildcards)
levers = Levers.from_dict(sm.params.levers)
window = key.window
trial = sm.params.trial
ocp = OCPSettings.from_dict(sm.params.ocp)
solver = SolverSettings.from_dict(sm.params.solver)
horizon = HorizonSettings.from_config(sm.params.ocp.get("horizon"))
name = f"solve {trial} {key.variant} {key.label}"

with step_log(sm.log[0], name) as log:
    data = rule_trial_data(sm.input, sm.params, levers)
    horizons = getattr(sm.input, "horizons", [])
    horizons = [horizons] if isinstance(horizons, str) else list(horizons)
    windows = read_windows(horizons[0], trial=trial) if horizons else None
    if windows is not None:
        check_windows(windows, data.n_steps, trial=trial, file=horizons[0])
    if window is not None:  # one window, against its own window's marker fit
        this = windows[window]
        data = window_data(data, this)
        log.info("window %d: trial nodes %d..%d (keeps %d..%d), %s start", this.index, this.start,
                 this.end, this.keep_start, this.keep_end - 1, data.start)  # fmt: skip
    if window is None and windows is not None and len(windows) > 1:  # stitch the windows
        if horizon.overlap // 2 < key.rate - 1:
            log.warning(
                "trial '%s', field 'ocp.horizon.overlap': half the overlap (%d nodes) is shorter than "
                "this rate's gap between included nodes (n = %d): a window's last kept nodes can lie "
                "beyond its last included node, where no marker holds the motion",
                trial, horizon.overlap // 2, key.rate,
            )  # fmt: skip
        residual_per_node, _ = read_marker_fit(sm.input.marker_fit, trial, start=sm.params.start)
        parts = [
            read_window_part(t, json.loads(Path(s).read_text()), wi, trial=trial)
            for t, s, wi in zip(sm.input.window_trajectories, sm.input.window_stats, windows)
        ]
        table, stats, result = stitch_solve(
            data, parts, residual_per_node, objective=key.objective, init=key.init, rate=key.rate,
            settings=ocp, solver=solver, horizon=horizon, trial=trial,
        )  # fmt: skip
        for cut in stats["cuts"]:
            log.info("cut at node %d (t = %.3f s): joint centres jump %.3f mm, torques %.3g N m, eq. 2 %.3g N m s",
                     cut["node"], cut["t"], cut["joint_centre_jump_mm"], cut["torque_jump"], cut["eq2_residual"])  # fmt: skip
    else:
        fit_stats = sm.input.marker_fit
        residual_per_node, fit = read_marker_fit(fit_stats, trial, start=data.start)
        if window is not None and fit.get("window") != windows[window].to_dict():
            raise DataError(
                f"the marker fit is of window {fit.get('window')}, this solve's is {windows[window].to_dict()}: "
                "rerun the trial's windows",
                trial=trial,
                file=fit_stats,
                field="window",
            )
        weights = marker_fit_weights(fit, data.mech.marker_names, trial=trial, file=fit_stats, levers=levers)
        table, stats, result = solve_step(
            data,
            residual_per_node,
            objective=key.objective,
            init=key.init,
            rate=key.rate,
            settings=ocp,
            solver=solver,
            trial=trial,
            levers=levers,
            weights=weights,
        )
        if window is not None:
            table, stats = window_outputs(table, stats, result, windows[window], horizon)
    log.info(summary_line(result))
    write_columns_atomic(sm.output.trajectory, table)
    write_json_atomic(sm.output.stats, stats)

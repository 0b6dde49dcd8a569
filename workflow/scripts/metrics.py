"""Rule metrics: errors.tsv and error_evolution.tsv of one trial's grid and baseline."""

import pandas as pd

from armocap.analysis.metrics import grid_metrics, load_solves, read_truth, split_timings
from armocap.errors import DataError
from armocap.files import write_tsv_atomic
from armocap.io.tables import filled_mask, read_clean_columns, residual_marker_names
from armocap.pipeline.logs import step_log

sm = snakemake
grid = sm.params.grid

with step_log(sm.log[0], f"metrics {sm.params.trial}") as log:
    keys = [(o, i, n) for o in grid["objectives"] for i in grid["inits"] for n in grid["rates"]]
    solves = load_solves((*k, t, s) for k, t, s in zip(keys, sm.input.trajectories, sm.input.stats))
    baseline = pd.read_csv(sm.input.baseline, sep="\t")
    first = next(iter(solves.values()))[0]
    times = first["t"].to_numpy()
    # the trial's markers: the model's, as every trajectory's <marker>_res columns hold them
    markers = residual_marker_names(first)
    try:
        filled = filled_mask(read_clean_columns(sm.input.clean), markers)
    except DataError as exc:
        raise exc.with_context(trial=sm.params.trial, file=sm.input.clean) from None
    truth = read_truth(sm.input.truth, times, sm.params.trial) if hasattr(sm.input, "truth") else None
    errors, evolution = grid_metrics(
        sm.params.trial,
        solves,
        baseline,
        markers=markers,
        rates=grid["rates"],
        filled=filled,
        truth=truth,
    )
    failed = errors[errors["status"] != "success"]
    log.info(
        "%d solves, %d failed: %s",
        len(errors),
        len(failed),
        ", ".join(f"{r.objective}/{r.init}/n{r.rate_n}" for r in failed.itertuples()) or "none",
    )
    errors, timings = split_timings(errors)
    write_tsv_atomic(sm.output.errors, errors)
    write_tsv_atomic(sm.output.timings, timings)
    write_tsv_atomic(sm.output.evolution, evolution)

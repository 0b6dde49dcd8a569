"""Rule metrics: errors.tsv and error_evolution.tsv of one trial's grid, its variants and baseline."""

import pandas as pd

from armocap.analysis.metrics import grid_metrics, load_solves, read_truth, split_timings, with_levers
from armocap.errors import DataError
from armocap.files import write_tsv_atomic
from armocap.io.tables import filled_mask, read_clean_columns, residual_marker_names
from armocap.names import BASELINE
from armocap.pipeline.logs import step_log

sm = snakemake
# [variant, objective, init, n] per solve, in the order of the inputs; the base's solves first
keys = [tuple(k) for k in sm.params.solves]

with step_log(sm.log[0], f"metrics {sm.params.trial}") as log:
    baseline = pd.read_csv(sm.input.baseline, sep="\t")
    truth = None
    tables, evolution, markers, filled = [], None, None, None
    for variant in dict.fromkeys(k[0] for k in keys):  # base first, then the variants in plan order
        entries = [
            (*k[1:], t, s) for k, t, s in zip(keys, sm.input.trajectories, sm.input.stats) if k[0] == variant
        ]
        solves = load_solves(entries)
        if markers is None:
            first = next(iter(solves.values()))[0]
            times = first["t"].to_numpy()
            # the trial's markers: the model's, as every trajectory's <marker>_res columns hold them
            markers = residual_marker_names(first)
            try:
                filled = filled_mask(read_clean_columns(sm.input.clean), markers)
            except DataError as exc:
                raise exc.with_context(trial=sm.params.trial, file=sm.input.clean) from None
            if hasattr(sm.input, "truth"):
                truth = read_truth(sm.input.truth, times, sm.params.trial)
        errors, evo = grid_metrics(
            sm.params.trial,
            solves,
            baseline,
            markers=markers,
            rates=sm.params.rates,
            filled=filled,
            truth=truth,
        )
        stats = [solves[k][1] for k in sorted(solves)]
        if variant == "base":
            evolution = evo  # Fig. 6: the trial's own grid
        else:
            errors = errors[errors["objective"] != BASELINE]  # the baseline once, with the base
        stats += [None] * (len(errors) - len(stats))
        tables.append(with_levers(errors, variant, sm.params.levers[variant], stats))
    errors = pd.concat(tables, ignore_index=True)
    failed = errors[errors["status"] != "success"]
    log.info(
        "%d solves, %d failed: %s",
        len(errors),
        len(failed),
        ", ".join(f"{r.variant}:{r.objective}/{r.init}/n{r.rate_n}" for r in failed.itertuples()) or "none",
    )
    errors, timings = split_timings(errors)
    write_tsv_atomic(sm.output.errors, errors)
    write_tsv_atomic(sm.output.timings, timings)
    write_tsv_atomic(sm.output.evolution, evolution)

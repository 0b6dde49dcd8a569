"""Rule horizons: a trial's horizons under ocp.horizon, one or overlapping windows
(docs/method.md#windowed-horizons), written before the fits so that each window is a job."""

from armocap.files import write_json_atomic
from armocap.io.tables import read_clean_columns
from armocap.ocp.horizon import HorizonSettings, horizons_record
from armocap.ocp.steps import solver_time_step
from armocap.pipeline.logs import step_log

sm = snakemake

with step_log(sm.log[0], f"horizons {sm.params.trial}") as log:
    settings = HorizonSettings.from_config(sm.params.horizon)
    times = read_clean_columns(sm.input.clean)["t"]
    solver_time_step(times, trial=sm.params.trial, file=sm.input.clean)  # equally spaced, or an error
    record = horizons_record(len(times) - 1, settings, times)
    windows = record["windows"]
    log.info("%d nodes, max_nodes %s, overlap %s: %d horizon%s", len(times), settings.max_nodes,
             settings.overlap, len(windows), "" if len(windows) == 1 else "s")  # fmt: skip
    for w in windows:
        log.info("  window %d: nodes %d..%d (t %.3f..%.3f s), keeps %d..%d", w["index"], w["start"],
                 w["end"], w["t_start"], w["t_end"], w["keep_start"], w["keep_end"] - 1)  # fmt: skip
    write_json_atomic(sm.output[0], record)

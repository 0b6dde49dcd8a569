"""Rule clean: read the trial's recording and write markers_clean.tsv and cleaning.json."""

from armocap.config import CleaningSettings, TrialConfig
from armocap.files import write_json_atomic, write_tsv_atomic
from armocap.pipeline.logs import step_log
from armocap.pipeline.windows import resolved_entry
from armocap.preprocess.cleaning import clean_trial

sm = snakemake

with step_log(sm.log[0], f"clean {sm.params.trial}") as log:
    entry, window_auto = resolved_entry(sm.params.trial, sm.params.entry)  # window auto: from the data
    trial = TrialConfig.from_dict(sm.params.trial, entry)
    calibration = None
    if sm.input.calibration:  # shoulder.centre calibrated: the calibration stage's centre
        import json
        from pathlib import Path

        calibration = json.loads(Path(sm.input.calibration[0]).read_text())
    table, report = clean_trial(
        trial, CleaningSettings.from_dict(sm.params.cleaning), calibration=calibration
    )
    for line in report.lines():
        log.info(line)
    write_tsv_atomic(sm.output.table, table)
    summary = report.to_dict()
    if window_auto is not None:
        log.info(
            "window auto: %s's speed above %g of its peak from %.3f to %.3f s",
            window_auto["marker"],
            window_auto["threshold"],
            *window_auto["window_s"],
        )
        summary["window_auto"] = window_auto
    write_json_atomic(sm.output.summary, summary)

"""Rule task: the trial's wheel (the configured circle, or a circle fit of the hand's path) -> task.json."""

from armocap.config import TrialConfig
from armocap.files import write_json_atomic
from armocap.io.tables import read_clean_columns
from armocap.pipeline.logs import step_log
from armocap.pipeline.windows import resolved_entry
from armocap.preprocess.task import describe, task_record

sm = snakemake

with step_log(sm.log[0], f"task {sm.params.trial}") as log:
    trial = TrialConfig.from_dict(sm.params.trial, resolved_entry(sm.params.trial, sm.params.entry)[0])
    task = task_record(trial, read_clean_columns(sm.input.clean))
    log.info(describe(task) if task else "the trial has no wheel (trials.<trial>.task.wheel)")
    write_json_atomic(sm.output.task, {"trial": sm.params.trial, "task": task})

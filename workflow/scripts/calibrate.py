"""Rule calibrate: the joint centres and axes with their methods, uncertainties and evidence: calibration.json."""

import dataclasses

from armocap.calibration.recording import motion_labels, read_calibration
from armocap.calibration.stage import CalibrationSettings, calibrate
from armocap.config import CleaningSettings, TrialConfig
from armocap.errors import ArmocapError
from armocap.files import write_json_atomic
from armocap.model.personalise import personalise
from armocap.pipeline.logs import step_log
from armocap.pipeline.windows import resolved_entry

sm = snakemake
# rule calibrate_subject: one calibration shared by the subject's trials, so that it holds no
# trial's own state (the motion window's shoulder path is each trial's, made by its personalise)
subject = getattr(sm.params, "subject", None)

with step_log(
    sm.log[0], f"calibrate {sm.params.trial}" if subject is None else f"calibrate subject {subject}"
) as log:
    trial = TrialConfig.from_dict(sm.params.trial, resolved_entry(sm.params.trial, sm.params.entry)[0])
    data, clean, ref, _ = read_calibration(trial, CleaningSettings.from_dict(sm.params.cleaning))
    # the paper's geometry of the reference frame: from that frame (not the static pose) and
    # without the fixed shoulder's motion limit, which holds for the motion window only
    frame_trial = dataclasses.replace(trial, personalise_from="first_frame", shoulder_max_motion=None)
    try:
        landmark_model = personalise(clean, frame_trial, frame=ref)
        result = calibrate(
            data,
            trial,
            CalibrationSettings.from_dict(sm.params.settings),
            landmark_model,
            ref=ref,
            motion_labels=motion_labels(trial) if subject is None else None,
        )
    except ArmocapError as exc:
        raise exc.with_context(trial=trial.name, file=data.file) from exc
    for joint, rec in result.record["joints"].items():
        chosen = rec["chosen"]
        log.info("%s: %s, centre %s m", joint, chosen.get("why") or chosen["source"], chosen["centre_m"])
    for warning in result.warnings:
        log.warning("trial %s: %s", trial.name, warning)
    if subject is not None:
        result.record["subject"] = {"id": subject, "trials": list(sm.params.trials)}
    write_json_atomic(sm.output.calibration, result.record)

"""Rule personalise: build the personalised arm from the first clean frame and write model.json."""

import json
from pathlib import Path

import numpy as np

from armocap.config import TrialConfig
from armocap.io.tables import read_clean
from armocap.model.personalise import personalise
from armocap.pipeline.logs import step_log
from armocap.pipeline.windows import resolved_entry

sm = snakemake

with step_log(sm.log[0], f"personalise {sm.params.trial}") as log:
    trial = TrialConfig.from_dict(sm.params.trial, resolved_entry(sm.params.trial, sm.params.entry)[0])
    # the cleaning summary's shoulder record (mode, source, a sphere fit) goes into the model
    summary = json.loads(Path(sm.input.summary).read_text())
    clean = read_clean(sm.input.clean)
    static_pose = (summary.get("clusters") or {}).get("static", {}).get("pose")
    model = personalise(clean, trial, shoulder_record=summary.get("shoulder"), static_pose=static_pose)
    if trial.method != "landmarks":  # the calibration's geometry, placed in frame 0
        from armocap.calibration.personalise import personalise_calibrated
        from armocap.io.tables import marker_array, shoulder_path

        record = json.loads(Path(sm.input.calibration[0]).read_text())
        if trial.shoulder_mode == "moving":  # the clean path is the calibrated centre (centre: calibrated)
            shoulder0 = shoulder_path(clean)[0]
        elif "subject" in record:  # the subject's calibration: the centre in this trial's first frame
            from armocap.calibration.recording import motion_labels
            from armocap.calibration.stage import trunk_shoulder_path

            trunk = record.get("trunk") or {}
            local, reference = trunk.get("shoulder_local_m"), trunk.get("reference_m")
            first = None
            if local is not None:
                first = trunk_shoulder_path(motion_labels(trial)[:1], reference, local)[0]
            shoulder0 = first if first is not None and np.isfinite(first).all() else None
        else:
            shoulder0 = (record.get("motion") or {}).get("shoulder_first_m")
        if shoulder0 is None:
            from armocap.errors import DataError

            raise DataError(
                "the calibrated shoulder centre has no position in the window's first frame (the "
                "shoulder labels give no pose there: fewer than three present); start the window where "
                "they are, or fill their gaps",
                trial=trial.name,
                file=str(trial.file),
                field=f"trials.{trial.name}.shoulder",
            )
        model = personalise_calibrated(
            model,
            marker_array(clean, names=model.marker_names)[0],
            shoulder0,
            trial,
            record,
            file=sm.input.calibration[0],
        )
        log.info(
            "geometry by the %s personalisation (calibration.json), placed in the window's first frame",
            trial.method,
        )
    elif trial.personalise_from == "static":  # the static trial's geometry, placed in frame 0
        from armocap.io.tables import marker_array, shoulder_path
        from armocap.mechanics.ik import place_in_frame

        model = place_in_frame(
            model, marker_array(clean, names=model.marker_names)[0], shoulder_path(clean)[0]
        )
        log.info("geometry from the static trial's mean pose, placed in the window's first frame by IK")
    for name, length in model.info["segment_lengths_m"].items():
        log.info(
            "%s: length %.4f m, mass %.3f kg",
            name,
            length,
            next(b.mass for b in model.bodies if b.name == name),
        )
    if trial.shoulder_mode == "moving":
        log.info(
            "moving shoulder (%s): it moves up to %.1f mm from its first position within the window",
            model.shoulder_source,
            1000 * model.info["shoulder_motion_max_m"],
        )
    else:
        log.info(
            "shoulder motion within the window: %.1f mm (limit %s)",
            1000 * model.info["shoulder_motion_max_m"],
            "none" if trial.shoulder_max_motion is None else f"{1000 * trial.shoulder_max_motion:.0f} mm",
        )
    model.to_json(sm.output.model)

"""Rule reference: armocap's joint angles against the lab's own (docs/method.md#the-labs-own-angles)."""

import json
from pathlib import Path

import pandas as pd

from armocap.analysis.reference import compare_angles, match_offset
from armocap.analysis.static_pose import static_pose
from armocap.config import TrialConfig
from armocap.errors import ArmocapError, DataError
from armocap.files import write_json_atomic, write_tsv_atomic
from armocap.io.readers import read_recording
from armocap.io.reference import read_reference
from armocap.model.arm import ArmModel
from armocap.pipeline.logs import step_log
from armocap.pipeline.windows import resolved_entry
from armocap.plots.angles import plot_reference
from armocap.plots.style import save_figure
from armocap.preprocess.onset import marker_speed, movement_window

STATIC_RMS_WARN_MM = 10.0
"""The static pose's marker RMS (mm) above which the log warns (the motion's IK: 2-8 mm on the UE ADL trials)."""

sm = snakemake
name = sm.params.trial
spec = sm.params.reference
trial = sm.params.trial_config

with step_log(sm.log[0], f"reference {name}") as log:
    try:
        time = spec["time"]
        rate, window, alignment = spec.get("rate"), None, {}
        recording = None
        if isinstance(time, dict) and ("onset" in time or "match" in time):
            recording = read_recording(trial["file"], trial.get("format"), trial=name)
            rate = rate or recording.rate
        if isinstance(time, dict) and "onset" in time:
            label = recording.resolve_label(time["onset"], field="reference.time.onset")
            _, _, window = movement_window(
                recording.times(),
                recording.positions([label])[:, 0, :],
                threshold=time.get("threshold", 0.03),
                marker=label,
                trial=name,
                file=str(trial["file"]),
                field="reference.time",
            )
            alignment = {"mode": "onset", **window}
        elif isinstance(time, dict) and "match" in time:
            label = recording.resolve_label(time["marker"], field="reference.time.marker")
            raw = pd.read_csv(spec["file"], sep="," if spec.get("format", "csv") == "csv" else "\t")
            if time["match"] not in raw.columns:
                raise DataError(
                    f"column '{time['match']}' is not in the file; columns: {', '.join(map(str, raw.columns))}",
                    file=spec["file"],
                    field="reference.time.match",
                )
            speed = marker_speed(recording.times(), recording.positions([label])[:, 0, :])
            try:
                alignment = match_offset(raw[time["match"]].to_numpy(dtype=float), speed, recording.times())
            except ValueError as exc:
                raise DataError(str(exc), file=spec["file"], field="reference.time.match") from None
            alignment = {"mode": "match", "column": time["match"], "marker": label, **alignment}
            time = {"offset": alignment["offset_s"]}
        ref = read_reference(
            spec["file"],
            format=spec.get("format", "csv"),
            columns=spec["columns"],
            time=time,
            rate=rate,
            window=window,
            recording_rate=rate,
            trial=name,
        )
        ours = pd.read_csv(sm.input.angles, sep="\t")
        zero = {"mode": spec.get("zero", "anatomical")}
        if zero["mode"] == "static":
            # the lab's angles are zero in the static trial's posture: armocap's less its own there
            entry, _ = resolved_entry(name, trial)
            pose = static_pose(
                ArmModel.from_json(sm.input.model[0]),
                TrialConfig.from_dict(name, entry),
                entry,
                forward=json.loads(Path(sm.input.angles_record[0]).read_text())["forward"],
                calibration=json.loads(Path(sm.input.calibration[0]).read_text())
                if sm.input.calibration
                else None,
            )
            shifted = {k: v for k, v in pose.angles_deg().items() if k in spec["columns"]}
            for k, v in shifted.items():
                ours[f"{k}_deg"] = ours[f"{k}_deg"] - v
            zero |= {
                "angles_deg": shifted,
                "ik_rms_mm": pose.ik_rms_mm,
                "ik_residuals_mm": pose.residuals_mm,
                "ik_iterations": pose.iterations,
                "static_file": str(trial["static"]["file"]),
                "static_window": list(trial["static"]["window"]),
                "all_angles_deg": pose.angles_deg(),
            }
            log.info(
                "zero static: the static pose's IK marker RMS %.2f mm; subtracted %s",
                pose.ik_rms_mm,
                ", ".join(f"{k} {v:+.2f} deg" for k, v in shifted.items()),
            )
            if pose.ik_rms_mm > STATIC_RMS_WARN_MM:
                log.warning(
                    "trial '%s': the model fits the static trial's markers at %.1f mm RMS (%s): the "
                    "static posture's shoulder centre or landmarks disagree with the model's geometry",
                    name,
                    pose.ik_rms_mm,
                    ", ".join(f"{m} {r:.1f}" for m, r in pose.residuals_mm.items()),
                )
        tables = []
        for source, rows in ours.groupby("source", sort=False):
            table = compare_angles(rows, ref)
            table.insert(0, "source", source)
            tables.append(table)
        comparison = pd.concat(tables, ignore_index=True)
    except ArmocapError as exc:
        raise exc.with_context(trial=name) from None
    ik = comparison[comparison["source"] == "ik"]
    for row in ik.itertuples():
        log.info(
            "%s (IK): r = %.4f, RMS %.2f deg, offset (lab - armocap) %+.2f deg, centred RMS %.2f deg over %d samples",
            row.joint,
            row.corr,
            row.rms_deg,
            row.offset_deg,
            row.rms_centred_deg,
            row.n,
        )
    if (ik["n"] == 0).all():
        log.warning("trial '%s': the lab's angles do not overlap the window in time", name)
    write_tsv_atomic(sm.output.comparison, comparison)
    write_tsv_atomic(sm.output.angles, ref)
    write_json_atomic(
        sm.output.record,
        {
            "trial": name,
            "file": str(Path(spec["file"])),
            "columns": dict(spec["columns"]),
            "alignment": alignment or {"mode": "column" if isinstance(time, str) else "offset", "time": time},
            "read": ref.attrs.get("reference", {}),
            "zero": zero,
        },
    )
    figure = plot_reference(ours[ours["source"] == "ik"], ref, ik, name, "ik", zero=zero["mode"])
    save_figure(figure, sm.output.png)

"""Rule angles: ISB joint angles, rates and torques of every result of one trial (docs/method.md#joint-angles)."""

import pandas as pd

from armocap.analysis.trial_angles import (
    angles_record,
    estimated_forward,
    result_angles,
    result_q,
    trial_thorax,
)
from armocap.errors import ArmocapError
from armocap.files import write_json_atomic, write_tsv_atomic
from armocap.io.readers import read_recording
from armocap.model.arm import ArmModel
from armocap.pipeline.logs import step_log

sm = snakemake
trial = sm.params.trial_config
name = sm.params.trial

with step_log(sm.log[0], f"angles {name}") as log:
    try:
        model = ArmModel.from_json(sm.input.model)
        ik = pd.read_csv(sm.input.ik, sep="\t")
        recording = (
            read_recording(trial["file"], trial.get("format"), trial=name) if trial.get("thorax") else None
        )
        forward, forward_record = trial.get("forward"), {}
        if not forward:
            forward, forward_record = estimated_forward(model, result_q(ik)[1], trial["vertical"])
            log.warning(
                "trial '%s': forward not given; the joint angles' thorax takes %s, the horizontal lab axis "
                "nearest the mean direction from the shoulder to the wrist (%.1f deg off it); set "
                "trials.%s.forward to fix it",
                name,
                forward,
                forward_record["angle_to_axis_deg"],
                name,
            )
        results = [("ik", ik), ("marker_fit", pd.read_csv(sm.input.marker_fit, sep="\t"))]
        baseline = pd.read_csv(sm.input.baseline, sep="\t")
        for rate, rows in baseline.groupby("rate_n", sort=True):
            results.append((f"baseline/n{rate}", rows.drop(columns=["rate_n", "k"]).reset_index(drop=True)))
        solve_tables = []
        for key, path in zip(sm.params.solves, sm.input.trajectories, strict=True):
            table = pd.read_csv(path, sep="\t")
            solve_tables.append(("{}/{}/n{}".format(*key), table))
        tables = []
        for source, table in results + solve_tables:
            tables.append(result_angles(model, table, source, trial, recording, forward))
        thorax = trial_thorax(trial, result_q(ik)[0], recording, forward)
    except ArmocapError as exc:
        raise exc.with_context(trial=name) from None
    for table, out in zip(tables[len(results) :], sm.output.solves, strict=True):
        write_tsv_atomic(out, table)
    write_tsv_atomic(sm.output.table, pd.concat(tables, ignore_index=True))
    write_json_atomic(sm.output.record, angles_record(name, trial, thorax, forward, forward_record))
    log.info("%d results, thorax: %s, side %s", len(tables), thorax.source, trial.get("side") or "right")

"""Rule ik: the admissible IK pose of every clean frame (model from model.json) -> ik.tsv."""

import time

from armocap.errors import DataError
from armocap.files import write_tsv_atomic
from armocap.io.tables import filled_mask, measured_marker_array, read_clean, shoulder_path
from armocap.mechanics.dnsm import build_mechanics
from armocap.mechanics.ik import solve_ik
from armocap.mechanics.tables import ik_table, residual_rms, time_step
from armocap.model.arm import ArmModel
from armocap.pipeline.logs import step_log

sm = snakemake

with step_log(sm.log[0], f"ik {sm.params.trial}") as log:
    clean = read_clean(sm.input.clean)
    model = ArmModel.from_json(sm.input.model)
    mech = build_mechanics(model, time_step(clean["t"]))
    # the model's markers, in its order; NaN (missing, and gap-filled unless cleaning.fit_filled): zero weight
    try:
        markers = measured_marker_array(clean, fit_filled=sm.params.fit_filled, names=mech.marker_names)
    except DataError as exc:  # a model marker the clean table lacks
        raise exc.with_context(trial=sm.params.trial, file=sm.input.clean) from None
    if not sm.params.fit_filled:
        log.info(
            "%d gap-filled marker samples left out of the fit (cleaning.fit_filled false)",
            filled_mask(clean, mech.marker_names).sum(),
        )
    start = time.perf_counter()
    # a moving shoulder: every frame's pose has its shoulder at the clean table's centre s(t)
    shoulder = shoulder_path(clean) if mech.moving else None
    result = solve_ik(mech, markers, q_start=model.q0, shoulder=shoulder)
    log.info(
        "IK of %d frames in %.3f s, %d converged, %d iterations at most",
        len(clean),
        time.perf_counter() - start,
        result.converged.sum(),
        result.iterations.max(),
    )
    table = ik_table(clean["t"], result, mech.marker_names)
    for _, r in residual_rms(table).iterrows():
        log.info("%s: RMS residual %.3f mm over %d frames", r["marker"], 1000 * r["rms_m"], r["n_frames"])
    write_tsv_atomic(sm.output.table, table)

"""Rule sta_stats: Table 1 (pairwise distances on rigid segments), its figure, the shoulder centre's."""

import json
from pathlib import Path

from armocap.files import write_tsv_atomic
from armocap.io.tables import clean_marker_names, read_clean
from armocap.pipeline.logs import step_log
from armocap.plots.data import plot_shoulder_centre
from armocap.plots.style import plot_sta_distances, save_figure
from armocap.preprocess.sta import distance_series, distance_statistics, pairs_from_config, pairs_of_trial

sm = snakemake

with step_log(sm.log[0], f"sta_stats {sm.params.trial}") as log:
    clean = read_clean(sm.input.clean)
    pairs, skipped = pairs_of_trial(pairs_from_config(sm.params.pairs), clean_marker_names(clean))
    names = clean_marker_names(clean)
    for p in skipped:
        missing = ", ".join(m for m in (p.a, p.b) if m not in names)
        log.info("pair %s (%s) left out: the trial's marker set has no %s", p.key, p.name, missing)
    series = distance_series(clean, pairs)
    stats = distance_statistics(series, pairs)
    for _, r in stats.iterrows():
        log.info(
            "%s: mean %.4f m, sd %.2e m over %d frames", r["name"], r["mean_m"], r["std_m"], r["n_frames"]
        )
    write_tsv_atomic(sm.output.series, series)
    write_tsv_atomic(sm.output.table, stats)
    save_figure(plot_sta_distances(series, stats, sm.params.trial), sm.output.png, sm.output.svg)
    summary = json.loads(Path(sm.input.summary).read_text())
    figure = plot_shoulder_centre(
        clean, summary, sm.params.trial, mode=sm.params.shoulder_mode, max_motion=sm.params.max_motion
    )
    save_figure(figure, sm.output.shoulder_png, sm.output.shoulder_svg)

"""Rule cluster_figure: the technical clusters' rigidity and the landmarks' reconstruction."""

import json
from pathlib import Path

from armocap.pipeline.logs import step_log
from armocap.plots.data import plot_clusters
from armocap.plots.style import save_figure

sm = snakemake

with step_log(sm.log[0], f"cluster_figure {sm.params.trial}") as log:
    summary = json.loads(Path(sm.input.summary).read_text())
    figure = plot_clusters(summary, sm.params.trial, max_residual=sm.params.max_residual)
    save_figure(figure, sm.output.png, sm.output.svg)
    log.info("clusters: %s", ", ".join(b for b in summary["clusters"] if b != "static"))

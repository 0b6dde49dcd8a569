"""Rule angles_figure: a trial's joint angles and torques over time (docs/method.md#joint-angles)."""

import json
from pathlib import Path

import pandas as pd

from armocap.pipeline.logs import step_log
from armocap.plots.angles import figure_sources, plot_angles
from armocap.plots.style import save_figure

sm = snakemake

with step_log(sm.log[0], f"angles figure {sm.params.trial}"):
    table = pd.read_csv(sm.input.table, sep="\t")
    record = json.loads(Path(sm.input.record).read_text())
    sources = figure_sources(table["source"].unique(), sm.params.preferred)
    save_figure(plot_angles(table, sm.params.trial, sources, record["thorax"], record["side"]), sm.output.png)

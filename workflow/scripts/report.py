"""Rule report: build results/report.html by Snakemake's report machinery for this run's config."""

from armocap.pipeline.logs import step_log
from armocap.pipeline.reporting import build_report

sm = snakemake

with step_log(sm.log[0], "report") as log:
    out = build_report(sm.params.snakefile, sm.params.config, sm.output[0], sm.params.config_files)
    log.info(out)

"""Rule summary: every trial's grid table in one file, results/summary.tsv."""

import pandas as pd

from armocap.files import write_tsv_atomic
from armocap.pipeline.logs import step_log

sm = snakemake

with step_log(sm.log[0], "summary"):
    tables = []
    for path in sm.input:
        table = pd.read_csv(path, sep="\t")
        # each trial's own grid first, then its variants in the order errors.tsv has them
        order = {v: i for i, v in enumerate(dict.fromkeys(table.get("variant", pd.Series(["base"]))))}
        table["_variant_order"] = table["variant"].map(order) if "variant" in table else 0
        tables.append(table)
    summary = pd.concat(tables, ignore_index=True).sort_values(
        ["trial", "_variant_order", "objective", "init", "rate_n"], kind="stable"
    )
    write_tsv_atomic(sm.output[0], summary.drop(columns="_variant_order"))

"""Rule export: OpenSim .mot/.sto/.trc and .csv files of a trial's chosen results (docs/pipeline.md#exports)."""

import shutil
from pathlib import Path

import pandas as pd

from armocap.analysis.exports import export_result
from armocap.errors import ArmocapError, ConfigError
from armocap.model.arm import ArmModel
from armocap.pipeline.logs import step_log

sm = snakemake
name = sm.params.trial

with step_log(sm.log[0], f"export {name}") as log:
    out = Path(sm.output.dir)
    try:
        model = ArmModel.from_json(sm.input.model)
        angles = pd.read_csv(sm.input.angles, sep="\t")
        trajectories = dict(zip(sm.params.sources, sm.input.trajectories, strict=True))
        missing = [s for s in sm.params.sources if s not in set(angles["source"])]
        if missing:
            raise ConfigError(
                f"export sources {missing} are not results of this trial; results: "
                f"{', '.join(dict.fromkeys(angles['source']))}",
                field=f"trials.{name}.export.sources",
            )
        tmp = out.with_name(out.name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        n = 0
        for source, path in trajectories.items():
            table = pd.read_csv(path, sep="\t")
            if "rate_n" in table.columns:  # a baseline rate's rows of ik_spline.tsv
                table = table[table["rate_n"] == int(source.split("/n")[-1])].reset_index(drop=True)
            rows = angles[angles["source"] == source].reset_index(drop=True)
            n += len(export_result(tmp, source, rows, table, model, sm.params.formats))
    except ArmocapError as exc:
        shutil.rmtree(out.with_name(out.name + ".tmp"), ignore_errors=True)
        raise exc.with_context(trial=name) from None
    tmp.rename(out)
    log.info("%d files of %d results (%s) in %s", n, len(trajectories), ", ".join(sm.params.formats), out)

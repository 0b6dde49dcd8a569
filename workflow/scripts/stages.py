"""Rule stages: the trial's per-stage NLP Functions compiled to C once (or recorded as interpreted)."""

from armocap.ocp.stages import compile_stages
from armocap.ocp.steps import trial_mechanics
from armocap.pipeline.logs import step_log

sm = snakemake
opts = sm.params.compile

with step_log(sm.log[0], f"stages {sm.params.trial}") as log:
    mech = trial_mechanics(sm.input.model, sm.input.clean, sm.params.trial)
    record = compile_stages(
        mech,
        sm.output.stages,
        enabled=opts["enabled"],
        compiler=opts["compiler"],
        flags=opts["flags"],
        trial=sm.params.trial,
    )
    if record["compiled"]:
        log.info(
            f"compiled {len(record['stages'])} stage Functions with {record['compiler_version']} "
            f"({' '.join(record['flags'])}) in {record['compile_s']:.1f} s"
        )
    else:
        log.warning(f"stage Functions interpreted: {record['reason']}")

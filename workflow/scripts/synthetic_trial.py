"""Rule synthetic_trial: regenerate the synthetic steering trial and compare it with the shipped one."""

import filecmp

import numpy as np
import pandas as pd

from armocap.pipeline.logs import step_log
from armocap.synth import SynthParams, generate, write_trial

sm = snakemake

with step_log(sm.log[0], "synthetic_trial") as log:
    params = SynthParams()
    log.info("parameters: %s", params)
    write_trial(generate(params), sm.output.csv, sm.output.truth)
    pairs = (
        (sm.output.csv, sm.input.shipped_csv),
        (sm.output.truth, sm.input.shipped_truth),
        (sm.output.sidecar, sm.input.shipped_sidecar),
    )
    for new, shipped in pairs:
        same = filecmp.cmp(new, shipped, shallow=False)
        if same or not str(new).endswith(".tsv"):
            log.info("%s %s %s", new, "equals" if same else "differs from", shipped)
            continue
        # the generator's inverse kinematics runs on the machine's BLAS kernels, whose last bits
        # differ between CPUs: say by how much, so that a reader can tell round-off from a change
        a, b = pd.read_csv(new, sep="\t"), pd.read_csv(shipped, sep="\t")
        largest = (
            float(np.nanmax(np.abs(a.to_numpy() - b.to_numpy()))) if a.shape == b.shape else float("inf")
        )
        log.info("%s differs from %s by at most %.3g", new, shipped, largest)

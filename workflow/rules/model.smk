# Model: personalisation from frame 0, inverse kinematics, mechanics verification.


rule personalise:
    """The personalised arm (geometry from frame 0, inertia from de Leva 1996): model.json."""
    input:
        clean="results/{trial}/markers_clean.tsv",
    output:
        model="results/{trial}/model.json",
    log:
        "results/{trial}/logs/personalise.log",
    benchmark:
        "results/{trial}/benchmarks/personalise.tsv"
    params:
        trial="{trial}",
        entry=lambda w: trial_entry(w.trial),
        code=code_hash("personalise"),
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/personalise.py"

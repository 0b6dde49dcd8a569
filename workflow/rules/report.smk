# The HTML report: the last job of every run, built with Snakemake's own report machinery.
# (Snakemake's --report-after-run would also do it, but it breaks `snakemake -n` on a fresh
# clone: it tries to build the report from files a dry run never made.)


rule report:
    """results/report.html from every report() output, with the config of this very run."""
    input:
        report_inputs(),
    output:
        "results/report.html",
    log:
        "results/logs/report.log",
    benchmark:
        "results/benchmarks/report.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        config=RUN_CONFIG,
        config_files=CONFIG_FILES,
        snakefile=workflow.main_snakefile,
        code=script_code("report"),
    script:
        "../scripts/report.py"

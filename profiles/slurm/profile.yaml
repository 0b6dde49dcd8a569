# SLURM cluster profile: every rule becomes a cluster job through Snakemake's SLURM executor plugin
# (pip install snakemake-executor-plugin-slurm, or `pip install -e '.[cluster]'`), except the
# local rules (the target list, the summary, the report and two quick figures: workflow/rules/common.smk),
# which run where Snakemake runs. Use it with:  snakemake --profile profiles/slurm
# The 78 solves per trial are independent jobs, so the cluster runs them side by side.
# docs/pipeline.md#running-on-a-cluster: partition, account, clusters without accounting, and
# the one command that checks a cluster before a long run.
executor: slurm
jobs: 100                    # jobs in the queue at once
latency-wait: 60             # s to wait for output files on a shared file system
retries: 1                   # a job killed by the cluster (node failure, pre-emption) is tried again
rerun-incomplete: true
keep-going: true             # a failed job never stops the other solves
default-resources:
  # Set your partition and account here (or per run: --default-resources slurm_partition=...,
  # which replaces this whole list; every rule declares its own memory and runtime):
  # slurm_partition: "compute"
  # slurm_account: "my_project"
  mem_mb: 2000               # rules ask for what they need with `resources:`; this is the fallback
  runtime: 10                # minutes
# A cluster without an accounting database (`sacct` says "Slurm accounting storage is disabled"):
# job states from squeue (it lists a finished job for MinJobAge, which must be at least 120 s),
# and no account.
# slurm-status-command: squeue
# slurm-no-account: true
set-threads:
  solve: 1                   # IPOPT with MUMPS runs single-threaded: one core per solve
logger: armocap              # one line per finished job and a summary (docs/pipeline.md#the-console)

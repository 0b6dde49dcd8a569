# Default profile, found automatically with the top-level Snakefile: a local run on this machine.
# Science settings live in config/config.yaml; this file only says how to run.
cores: 2
printshellcmds: false
rerun-incomplete: true
keep-going: true
latency-wait: 5
show-failed-logs: true

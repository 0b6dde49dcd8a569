# Helpers: config validation and look-ups, wildcard constraints, final targets. No rules here.
import copy
import json
import os
import re
import sys
from pathlib import Path
from dataclasses import replace
from types import SimpleNamespace

from snakemake.exceptions import WorkflowError
from snakemake.logging import logger

from armocap.config import (
    benchmark_section,
    default_calibration,
    has_wheel,
    merged_cleaning,
    shoulder_text,
    trial_start,
    validate_config,
)
from armocap.errors import ConfigError
from armocap.keys import SolveKey
from armocap.names import GRID_OBJECTIVES, INITS
from armocap.pipeline.codehash import script_code_hash, use_import_cache
from armocap.pipeline.logs import TRACEBACK_ENV
from armocap.pipeline.reporting import CONFIG_FILES_ENV
from armocap.pipeline.variants import BASE, plan
from armocap.study import expand_study, subject_calibrations
from armocap.plots.plan import (
    GRID_FIGURES,
    TRAJECTORY_FIGURES,
    TRUTH_FIGURES,
    figure_rates,
    trajectory_figure_keys,
)


def stop_on_config_error(exc):
    """Print a config error once, as one message, and stop: no traceback (the config is wrong,
    not the code). Raised as a WorkflowError, Snakemake would print it with the Snakefile's
    line and a traceback fragment."""
    logger.error(f"invalid configuration: {exc}")
    sys.exit(1)


def used_config_files():
    """The config files this run's config comes from, in the order they apply: the Snakefile's
    config/config.yaml (unless --replace-workflow-config drops it for the command line's), each
    --configfile, and "--config" for values given there. The report's child Snakemake, whose
    config file is a temporary copy, gets the run's own list from the report job."""
    if os.environ.get(CONFIG_FILES_ENV):
        return json.loads(os.environ[CONFIG_FILES_ENV])
    given = [
        os.path.relpath(f) if Path(f).is_relative_to(Path.cwd()) else str(f)
        for f in workflow.overwrite_configfiles
    ]
    replaced = workflow.config_settings.replace_workflow_config and workflow.config_settings.overwrite_config
    own = [] if replaced else [str(f) for f in workflow.configfiles if str(f) not in given]
    extra = ["--config"] if workflow.config_settings.config else []
    return [*own, *given, *extra]


INPUT_FILES = (
    (("file",), "the recording"),
    (("static", "file"), "the static trial"),
    (("calibration", "file"), "the calibration recording"),
    (("reference", "file"), "the reference angles"),
)


def check_input_files(config, bench_data):
    """Every file a trial names exists (or is written by the pipeline: a benchmark case's, in
    ``bench_data``): a missing one stops the run before any job, as one line naming the trial,
    file and field."""
    bench = Path(bench_data) if bench_data else None
    for name, trial in config["trials"].items():
        for keys, what in INPUT_FILES:
            node = trial
            for key in keys:
                node = node.get(key) if isinstance(node, dict) else None
            if not node:
                continue
            path = Path(node)
            if not path.exists() and not (bench is not None and path.parent == bench):
                raise ConfigError(
                    f"{what} does not exist (paths are relative to the project root)",
                    trial=name,
                    file=str(path),
                    field=f"trials.{name}.{'.'.join(keys)}",
                )


# an input error's traceback under --verbose (armocap.pipeline.logs): the jobs inherit the variable
if workflow.output_settings.verbose:
    os.environ.setdefault(TRACEBACK_ENV, "1")

CONFIG_FILES = used_config_files()
CONFIG_TEXT = ", ".join(CONFIG_FILES) or "(no config file)"

# the config as the run was given it, before the trial sheet, the subjects and the benchmark set
# become trials: the report's own Snakemake run (rule report) expands it again, as this one did
RUN_CONFIG = copy.deepcopy(config)

try:
    # the trial sheet's rows and the trials' subjects (subjects:) become plain trials first
    STUDY = expand_study(config, "config/schema.yaml", file=CONFIG_TEXT)
    # the benchmark set's trials (<case>-<method>) join the config's before it is validated
    BENCHMARK = benchmark_section(config.get("benchmark"), "config/schema.yaml", file=CONFIG_TEXT)
    BENCH_TRIALS = {}
    if BENCHMARK:
        from armocap.synth.study import benchmark_cases, benchmark_trials, case_of

        BENCH_TRIALS = benchmark_trials(BENCHMARK)
        config["trials"] = {**(config.get("trials") or {}), **BENCH_TRIALS}
    try:
        validate_config(config, "config/schema.yaml", file=CONFIG_TEXT)
        check_input_files(config, BENCHMARK["data"] if BENCHMARK else None)
    except ConfigError as exc:
        raise STUDY.locate(exc) from None
    # subject -> the trial that lends its shared calibration its marker set, and its entry
    SUBJECT_CALIBRATIONS = subject_calibrations(config, STUDY)
except ConfigError as exc:
    stop_on_config_error(exc)
SUBJECTS = sorted(SUBJECT_CALIBRATIONS)
BENCH_CASES = benchmark_cases(BENCHMARK) if BENCHMARK else []
# a trial's calibration entry when its config names none (then only a method that uses it runs it)
DEFAULT_CALIBRATION = default_calibration("config/schema.yaml")
BENCH_DATA = BENCHMARK["data"] if BENCHMARK else ""

TRIALS = sorted(config["trials"])
# Each trial's variants (the levers beyond the paper: grid.contact, grid.weights,
# grid.marker_sets and grid.ablation) and their solves; the base is the trial's own grid.
try:
    PLANS = plan(config)
except ConfigError as exc:
    stop_on_config_error(exc)
for _trial, _plan in PLANS.items():
    for _why in _plan.skipped:
        logger.warning(f"levers: {_why}: skipped for trial '{_trial}'")
VARIANTS = sorted({v for p in PLANS.values() for v in p.variants})
if os.environ.get(CONFIG_FILES_ENV):
    # the report's child (validated above): what the introduction says about the run, for
    # report/workflow.rst, whose template sees the config only
    config["report_intro"] = {
        "config_files": CONFIG_FILES,
        "shoulders": {t: shoulder_text(config["trials"][t]["shoulder"]) for t in TRIALS},
    }
# The one software environment of every rule, for --sdm conda (the default install is pip).
ARMOCAP_ENV = "../envs/armocap.yaml"
SCRIPTS = Path(workflow.basedir) / "workflow" / "scripts"


# Rules that never become cluster jobs: the target list, the cross-trial table, the report
# (it runs Snakemake itself) and the quick truth and cluster figures.
localrules:
    all,
    horizons,
    benchmark,
    summary,
    study,
    report,
    truth_figure,
    cluster_figure,


def one_of(names):
    """A wildcard constraint that matches exactly one of ``names``."""
    return "|".join(map(re.escape, names))


wildcard_constraints:
    trial=one_of(TRIALS),
    subject=one_of(SUBJECTS) if SUBJECTS else "(?!)",
    case=one_of(BENCH_CASES) if BENCH_CASES else "(?!)",
    variant=one_of(VARIANTS) if VARIANTS else "(?!)",
    objective=one_of(GRID_OBJECTIVES),
    init=one_of(INITS),
    rate=r"[1-9][0-9]*",
    window=r"[0-9]+",


# the parsed imports behind the code hashes, kept between runs (keyed by each file's text)
use_import_cache(Path(".snakemake") / "armocap" / "code_imports.json")


def script_code(name):
    """The code hash of workflow/scripts/<name>.py: every library module it imports, followed
    transitively, so that an edit under src/ reruns exactly the rules that run the edited code."""
    return script_code_hash(SCRIPTS / f"{name}.py")


def active_solver():
    """The budget and the options of the configured solver only: an edit of another solver's
    options changes no solve's parameters."""
    s = config["solver"]
    return {
        "name": s["name"],
        "max_iter": s["max_iter"],
        "max_wall_time": s["max_wall_time"],
        s["name"]: s[s["name"]],
    }


def trial_entry(trial):
    """The trial's own config entry (defaults filled in): the only config a trial's rules see.
    Without its start, which only the fits receive (start_of), its ablation switch, which only
    plans the levers, and its calibration and measured lengths, which only the calibration reads
    (calibration_entry): none of them reruns a cleaning."""
    entry = {
        k: v for k, v in config["trials"][trial].items() if k not in ("start", "ablation", "calibration")
    }
    entry["subject"] = {k: v for k, v in entry["subject"].items() if k != "lengths"}
    return entry


def calibration_entry(trial):
    """The trial's entry as the calibration reads it: with its calibration and measured lengths."""
    return {k: v for k, v in config["trials"][trial].items() if k not in ("start", "ablation")}


def needs_calibration(trial):
    """Whether the trial runs the calibration stage: its config sets a calibration key (its entry
    is not the schema's default), or its personalisation or shoulder centre uses it."""
    entry = config["trials"][trial]
    shoulder = entry["shoulder"]
    calibrated = isinstance(shoulder, dict) and shoulder["centre"] == "calibrated"
    configured = entry["calibration"] != DEFAULT_CALIBRATION
    return configured or entry["personalise"]["method"] != "landmarks" or calibrated


def trial_cleaning(trial):
    """Global cleaning settings with the trial's overrides."""
    return merged_cleaning(config["cleaning"], config["trials"][trial])


def clean_settings(trial):
    """The cleaning settings of the trial for its cleaning job (all but fit_filled), so that
    switching the fits' use of filled samples reruns no cleaning."""
    return {k: v for k, v in trial_cleaning(trial).items() if k != "fit_filled"}


def shoulder_mode(trial):
    """fixed or moving: the list form of a trial's shoulder is fixed."""
    shoulder = config["trials"][trial]["shoulder"]
    return shoulder["mode"] if isinstance(shoulder, dict) else "fixed"


def trial_fit_filled(trial):
    """The trial's cleaning.fit_filled: whether gap-filled samples enter the fits (IK, the
    marker fit, eq. 5, the baseline). The only cleaning setting those rules receive."""
    return bool(trial_cleaning(trial)["fit_filled"])


def generated(path):
    """Whether ``path`` is written by the pipeline itself (a benchmark case's recording)."""
    return bool(BENCH_DATA) and Path(path).parent == Path(BENCH_DATA)


def ocp_params():
    """The ocp section without start: each trial's rules receive their own effective start
    (start_of), so that a trial's start reruns that trial only."""
    return {k: v for k, v in config["ocp"].items() if k != "start"}


def start_of(trial):
    """rest or free: the trial's start (trials.<trial>.start, else ocp.start)."""
    return trial_start(config, trial)


def raw_file(wildcards):
    """The trial's recording; a missing file stops here, naming the trial, file and field."""
    path = Path(config["trials"][wildcards.trial]["file"])
    if not path.exists() and not generated(path):
        raise WorkflowError(
            f"trial '{wildcards.trial}', file '{path}', field 'trials.{wildcards.trial}.file': "
            "the recording does not exist (paths are relative to the project root)"
        )
    return str(path)


def has_landmarks(trial):
    """Whether the trial carries landmarks of a static trial by clusters (its clusters figure)."""
    markers = config["trials"][trial]["markers"].values()
    return any(isinstance(m, dict) and m.get("source") == "static" for m in markers)


def static_file(wildcards):
    """The trial's static calibration trial, if it has one (an input of its cleaning)."""
    static = config["trials"][wildcards.trial].get("static")
    if not static:
        return []
    path = Path(static["file"])
    if not path.exists():
        raise WorkflowError(
            f"trial '{wildcards.trial}', file '{path}', field 'trials.{wildcards.trial}.static.file': "
            "the static trial does not exist (paths are relative to the project root)"
        )
    return [str(path)]


def calibration_file(wildcards):
    """The trial's calibration recording, if it has one of its own (an input of its calibration)."""
    cal = config["trials"][wildcards.trial].get("calibration") or {}
    if "file" not in cal:
        return []
    path = Path(cal["file"])
    if not path.exists() and not generated(path):
        raise WorkflowError(
            f"trial '{wildcards.trial}', file '{path}', field 'trials.{wildcards.trial}.calibration.file': "
            "the calibration recording does not exist (paths are relative to the project root)"
        )
    return [str(path)]


def calibration_path(trial):
    """The trial's calibration.json: its subject's shared one (a trial naming a subject and no
    calibration entry of its own), else its own."""
    subject = STUDY.shared.get(trial)
    if subject is not None:
        return f"results/subjects/{subject}/calibration.json"
    return f"results/{trial}/calibration.json"


def subject_trial(wildcards):
    """The trial that lends the subject's calibration its recording, marker set and cleaning."""
    return SUBJECT_CALIBRATIONS[wildcards.subject]["trial"]


def subject_calibration_entry(subject):
    """The subject's calibration entry as the calibration reads it (a trial entry: the subject's
    first trial's, its static and calibration the subject's)."""
    return SUBJECT_CALIBRATIONS[subject]["entry"]


def subject_recording(what):
    """An input function: the recording of the subject's calibration trial (raw, static or the
    calibration file), checked as the trial's own are."""

    def inputs(wildcards):
        w = SimpleNamespace(trial=subject_trial(wildcards))
        return {"raw": raw_file, "static": static_file, "calibration": calibration_file}[what](w)

    return inputs


def calibration_input(wildcards):
    """calibration.json for a personalisation that uses it (method functional or optimised), else
    none: the paper's personalisation neither waits for nor reruns with the calibration."""
    if config["trials"][wildcards.trial]["personalise"]["method"] == "landmarks":
        return []
    return [calibration_path(wildcards.trial)]


def calibrated_shoulder_input(wildcards):
    """calibration.json for a trial whose shoulder centre is the calibrated one (its cleaning
    carries it), else none."""
    shoulder = config["trials"][wildcards.trial]["shoulder"]
    if isinstance(shoulder, dict) and shoulder["centre"] == "calibrated":
        return [calibration_path(wildcards.trial)]
    return []


def zero_static_input(wildcards, path):
    """``path`` (a file, a pattern of the trial or a list) for a trial whose lab's angles are zero
    in the static posture (reference.zero static), else none."""
    if config["trials"][wildcards.trial]["reference"].get("zero", "anatomical") != "static":
        return []
    if isinstance(path, str):
        return [path.format(trial=wildcards.trial)]
    return list(path or [])


def benchmark_trial_targets(t):
    """What a benchmark trial contributes: its calibration, truth errors, findings and ablation."""
    targets = [
        f"results/{t}/calibration.json",
        f"results/{t}/metrics/errors.tsv",
        f"results/{t}/findings.tsv",
    ]
    if has_ablation(t):
        targets.append(f"results/{t}/ablation/findings.tsv")
    return targets


BENCH_OUTPUTS = {
    name: f"results/benchmark/{name}.tsv"
    for name in ("cases", "errors", "summary", "goals", "levers", "lever_changes", "findings", "calibration")
}
BENCH_FIGURES = ("methods", "paired", "levers", "calibration")


def benchmark_targets():
    """The benchmark set's tables and figures (none without a benchmark section)."""
    if not BENCHMARK:
        return []
    return [*BENCH_OUTPUTS.values(), *(f"results/benchmark/figures/{f}.png" for f in BENCH_FIGURES)]


def benchmark_outputs():
    out = {}
    for name, path in BENCH_OUTPUTS.items():
        out[name] = report(
            path,
            caption=f"../../report/benchmark_{name}.rst",
            category="Benchmark set",
            subcategory="tables",
            labels={"item": f"{name}.tsv"},
        )
    for name in BENCH_FIGURES:
        out[f"{name}_png"] = report(
            f"results/benchmark/figures/{name}.png",
            caption=f"../../report/benchmark_fig_{name}.rst",
            category="Benchmark set",
            subcategory="figures",
            labels={"figure": name},
        )
        out[f"{name}_svg"] = f"results/benchmark/figures/{name}.svg"
    return out


def final_targets():
    targets = []
    for t in TRIALS:
        if t in BENCH_TRIALS:
            targets += benchmark_trial_targets(t)
            continue
        targets += [
            f"results/{t}/markers_clean.tsv",
            f"results/{t}/sta_distances.tsv",
            f"results/{t}/model.json",
            *([calibration_path(t)] if needs_calibration(t) else []),
            f"results/{t}/ik.tsv",
            f"results/{t}/checks/mechanics.json",
            *(
                f"results/{t}/checks/{name}.png"
                for name in ("energy", "momentum", "constraints", "convergence")
            ),
            f"results/{t}/marker_fit/stats.json",
            *grid_targets(t),
            f"results/{t}/metrics/errors.tsv",
            f"results/{t}/findings.tsv",
            f"results/{t}/angles.tsv",
            f"results/{t}/figures/angles.png",
            *([f"results/{t}/export"] if export_formats(t) else []),
            *(
                [f"results/{t}/reference/comparison.tsv", f"results/{t}/figures/reference.png"]
                if has_reference(t)
                else []
            ),
            *([f"results/{t}/figures/animation.html"] if ANIMATION_KEY in grid_keys() else []),
            *(f"results/{t}/figures/{name}.png" for name in CAPTIONS if name not in TRUTH_FIGURES),
        ]
        if config["trials"][t].get("truth"):
            targets += [f"results/{t}/figures/{name}.png" for name in TRUTH_FIGURES]
        if has_landmarks(t):
            targets.append(f"results/{t}/figures/clusters.png")
        if has_wheel(config["trials"][t]):
            targets.append(f"results/{t}/task.json")
        if has_ablation(t):
            targets += [f"results/{t}/ablation/ablation.tsv", f"results/{t}/figures/ablation.png"]
    targets.append("results/summary.tsv")
    if STUDY_TRIALS:
        targets += ["results/study.tsv", "results/figures/study.png"]
    return targets + benchmark_targets()


def all_targets():
    """What `snakemake -j2` builds: every final target, then the HTML report."""
    return [*final_targets(), "results/report.html"]


GRID = config["grid"]
TRAJECTORY_FIGURE_KEYS = set(trajectory_figure_keys(GRID["objectives"], GRID["inits"], GRID["rates"]))
CAPTIONS = {
    "fig3_residuals": ("fig3.rst", "Fig. 3 marker residuals"),
    "fig4_errors_constant": ("fig4.rst", "Fig. 4 error vs rate (constant guess)"),
    "fig5_errors_linear": ("fig5.rst", "Fig. 5 error vs rate (linear guess)"),
    "fig6_error_evolution": ("fig6.rst", "Fig. 6 error per node"),
    "fig7_shoulder_torques": ("fig7.rst", "Fig. 7 shoulder torques"),
    "fig8_elbow_torques": ("fig8.rst", "Fig. 8 elbow torques"),
    "fig9_wrist_torques": ("fig9.rst", "Fig. 9 wrist torques"),
    "solver_effort": ("solver_effort.rst", "iterations and solve time"),
    "joint_centre_errors": ("fig_truth.rst", "true joint-centre error"),
    "orientation_errors": ("fig_orientation.rst", "true segment orientation error"),
}


# The animation: min. torque change at the torque figures' low rate against the 100 Hz solution
# (n = 1 of the same objective, else the marker fit) and the baseline; planned only when the grid
# holds that solve.
ANIMATION_KEY = ("min_torque_change", "linear", figure_rates(GRID["rates"])[1])
ANIMATION_FULL = "min_torque_change" if 1 in GRID["rates"] else "marker_fit"


def animation_full_dir():
    if ANIMATION_FULL == "min_torque_change":
        return solve_dir("{trial}", "min_torque_change", "linear", 1)
    return "results/{trial}/marker_fit"


def solve_priority(wildcards):
    """Scheduling order of the grid (never its results): first the solves the trajectory figures
    read, so that those are drawn while the grid runs; then the low rates, the longest solves,
    before the short high-rate ones, so that no core idles at the end of the grid."""
    key = (wildcards.objective, wildcards.init, int(wildcards.rate))
    return int(wildcards.rate) + (100 if key in TRAJECTORY_FIGURE_KEYS else 0)


def variant_dir(trial, variant=BASE):
    """Where a variant's marker fit and solves live: the trial's own results for the base."""
    return f"results/{trial}" if variant == BASE else f"results/{trial}/variants/{variant}"


HORIZON = config["ocp"]["horizon"]

SOLVE_PATTERNS = {
    # the solve rules' outputs, spelt by armocap.keys.SolveKey.path with the wildcards as values
    (variant, window): SolveKey("{objective}", "{init}", "{rate}", variant, window)
    for variant in (BASE, "{variant}")
    for window in (None, "{window}")
}


def solve_output(name, variant=BASE, window=None):
    """A solve rule's output ``name`` as a pattern (trajectory.tsv, stats.json)."""
    return SOLVE_PATTERNS[(variant, window)].path("{trial}", name)


def horizons_input(wildcards):
    """The trial's horizons.json where ocp.horizon is set (docs/method.md#windowed-horizons)."""
    return [] if HORIZON is None else [f"results/{wildcards.trial}/horizons.json"]


def trial_windows(trial):
    """The indices of a windowed trial's windows, [] for one horizon (ocp.horizon null, or a
    window within max_nodes); waits for the checkpoint horizons, which counts them."""
    if HORIZON is None:
        return []
    record = json.loads(Path(checkpoints.horizons.get(trial=trial).output[0]).read_text())
    return list(range(len(record["windows"]))) if len(record["windows"]) > 1 else []


def window_files(kind, name):
    """An input function: the file ``name`` of each window of the marker fit (``kind``
    marker_fit) or of the solve (``solve``) the job stitches; none for one horizon."""

    def files(wildcards):
        windows = trial_windows(wildcards.trial)
        if kind == "solve":
            key = SolveKey.from_wildcards(wildcards)
            return [replace(key, window=i).path(wildcards.trial, name) for i in windows]
        base = variant_dir(wildcards.trial, getattr(wildcards, "variant", BASE))
        return [f"{base}/marker_fit/windows/w{i}/{name}" for i in windows]

    return files


def solve_dir(trial, objective, init, rate, variant=BASE):
    """A solve's directory (armocap.keys.SolveKey.path: the one place that spells it)."""
    return SolveKey(objective, init, rate, variant).path(trial)


def grid_keys():
    return [(o, i, n) for o in GRID["objectives"] for i in GRID["inits"] for n in GRID["rates"]]


def variant_solves(trial):
    """Every solve of the trial, (variant, objective, init, n): the base's grid first."""
    return [(v, *k) for v, keys in PLANS[trial].solves.items() for k in keys]


def lever_params(trial, variant=BASE):
    """The levers of a variant, as the marker fit's and the solves' scripts take them."""
    return PLANS[trial].levers(variant).to_dict()


def task_input(wildcards):
    """task.json (the wheel) for a marker fit or solve whose levers hold the contact, else none:
    the paper's solves do not wait for, or rerun with, the wheel."""
    variant = getattr(wildcards, "variant", BASE)
    if PLANS[wildcards.trial].levers(variant).contact == "wheel":
        return [f"results/{wildcards.trial}/task.json"]
    return []


def custom_weights():
    """ocp.weights' map (the custom weighting), or None."""
    w = config["ocp"]["weights"]
    return dict(w) if isinstance(w, dict) else None


def metrics_inputs(wildcards):
    t = wildcards.trial
    solves = variant_solves(t)
    inputs = {
        "clean": f"results/{t}/markers_clean.tsv",  # the <marker>_filled flags (held-out residual)
        "marker_fit": f"results/{t}/marker_fit/stats.json",
        "baseline": f"results/{t}/baseline/ik_spline.tsv",
        "trajectories": [f"{solve_dir(t, o, i, n, v)}/trajectory.tsv" for v, o, i, n in solves],
        "stats": [f"{solve_dir(t, o, i, n, v)}/stats.json" for v, o, i, n in solves],
    }
    truth = config["trials"][t].get("truth")
    if truth:
        inputs["truth"] = truth
    return inputs


def figure_inputs(wildcards):
    t = wildcards.trial
    return {
        "errors": f"results/{t}/metrics/errors.tsv",
        "evolution": f"results/{t}/metrics/error_evolution.tsv",
        "timings": f"results/{t}/metrics/timings.tsv",
        "marker_fit_stats": f"results/{t}/marker_fit/stats.json",
        "marker_fit": f"results/{t}/marker_fit/trajectory.tsv",
        "trajectories": [f"{solve_dir(t, *k)}/trajectory.tsv" for k in grid_keys()],
    }


def trajectory_figure_inputs(wildcards):
    """Only the solves that Fig. 3 and Figs. 7-9 show, so that they are drawn during the grid."""
    t = wildcards.trial
    keys = trajectory_figure_keys(GRID["objectives"], GRID["inits"], GRID["rates"])
    return {
        "marker_fit": f"results/{t}/marker_fit/trajectory.tsv",
        "trajectories": [f"{solve_dir(t, *k)}/trajectory.tsv" for k in keys],
    }


def figure_outputs(names):
    out = {}
    for name in names:
        caption, label = CAPTIONS[name]
        out[name] = report(
            f"results/{{trial}}/figures/{name}.png",
            caption=f"../../report/{caption}",
            category="{trial}",
            subcategory="5 Figures",
            labels={"trial": "{trial}", "figure": label},
        )
        out[f"{name}_svg"] = f"results/{{trial}}/figures/{name}.svg"
    return out


def grid_figure_outputs():
    out = figure_outputs(GRID_FIGURES)
    out["findings"] = report(
        "results/{trial}/findings.tsv",
        caption="../../report/findings.rst",
        category="{trial}",
        subcategory="3 The paper's findings, checked",
        labels={"trial": "{trial}", "item": "findings"},
    )
    out["smoothness"] = "results/{trial}/metrics/torque_smoothness.tsv"
    return out


def grid_targets(trial):
    return [f"{solve_dir(trial, o, i, n, v)}/stats.json" for v, o, i, n in variant_solves(trial)]


def has_ablation(trial):
    """Whether the trial has ablation variants (its ablation table, findings and figure)."""
    return bool(PLANS[trial].ablation)


def ablation_variants(trial):
    """The ablation's variants of the trial: name -> levers and a reader's label."""
    p = PLANS[trial]
    return {v: {**p.levers(v).to_dict(), "label": p.label(v)} for v in p.ablation}


def report_inputs():
    """Everything the report shows: all final targets."""
    return final_targets()


def export_formats(trial):
    """The trial's export formats (trials.<trial>.export.formats; none: no export)."""
    return list((config["trials"][trial].get("export") or {}).get("formats") or [])


def result_sources(trial):
    """Every result of the trial that angles.tsv holds, with the table it comes from."""
    sources = {
        "ik": f"results/{trial}/ik.tsv",
        "marker_fit": f"results/{trial}/marker_fit/trajectory.tsv",
    }
    sources.update({f"baseline/n{n}": f"results/{trial}/baseline/ik_spline.tsv" for n in GRID["rates"]})
    sources.update(
        {f"{o}/{i}/n{n}": f"{solve_dir(trial, o, i, n)}/trajectory.tsv" for o, i, n in grid_keys()}
    )
    return sources


def export_sources(trial):
    """The results the trial exports (trials.<trial>.export.sources; absent: IK, the marker fit and
    every solve of the grid; checked when the workflow is parsed)."""
    known = result_sources(trial)
    chosen = (config["trials"][trial].get("export") or {}).get("sources")
    if chosen is None:
        return [s for s in known if not s.startswith("baseline/")]
    return list(chosen)


def check_exports():
    """Refuse an export source that is not a result of its trial, naming the field."""
    for t in TRIALS:
        known = result_sources(t)
        chosen = (config["trials"][t].get("export") or {}).get("sources") or []
        unknown = [s for s in chosen if s not in known]
        if unknown:
            stop_on_config_error(
                ConfigError(
                    f"{unknown} are not results of this trial; results are ik, marker_fit, "
                    f"baseline/n<k> and <objective>/<init>/n<k> of the grid (e.g. {next(reversed(known))})",
                    trial=t,
                    file=CONFIG_TEXT,
                    field=f"trials.{t}.export.sources",
                )
            )


def has_reference(trial):
    """Whether the trial compares its angles with the lab's (trials.<trial>.reference)."""
    return bool(config["trials"][trial].get("reference"))


# the study's trials: every trial but the benchmark set's (which has its own tables)
STUDY_TRIALS = [t for t in TRIALS if t not in BENCH_TRIALS]
check_exports()

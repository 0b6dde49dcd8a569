# Results: the interpolation baseline, metrics of the grid, the figures, the summary across trials.


rule ik_spline:
    """Baseline without optimal control: IK poses at the included nodes joined by a cubic spline."""
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
    output:
        table="results/{trial}/baseline/ik_spline.tsv",
    log:
        "results/{trial}/logs/ik_spline.log",
    benchmark:
        "results/{trial}/benchmarks/ik_spline.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        trial="{trial}",
        rates=config["grid"]["rates"],
        fit_filled=lambda w: trial_fit_filled(w.trial),
        code=script_code("ik_spline"),
    script:
        "../scripts/ik_spline.py"


rule metrics:
    """errors.tsv (one row per solve and baseline rate), error_evolution.tsv (per node), timings.tsv."""
    input:
        unpack(metrics_inputs),
    output:
        errors=report(
            "results/{trial}/metrics/errors.tsv",
            caption="../../report/errors.rst",
            category="{trial}",
            subcategory="4 The grid",
            labels={"trial": "{trial}", "item": "errors.tsv (grid table)"},
        ),
        evolution="results/{trial}/metrics/error_evolution.tsv",
        timings="results/{trial}/metrics/timings.tsv",
    log:
        "results/{trial}/logs/metrics.log",
    benchmark:
        "results/{trial}/benchmarks/metrics.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        trial="{trial}",
        rates=config["grid"]["rates"],
        solves=lambda w: variant_solves(w.trial),
        levers=lambda w: {v: lever_params(w.trial, v) for v in PLANS[w.trial].solves},
        code=script_code("metrics"),
    script:
        "../scripts/metrics.py"


rule ablation:
    """The levers against the paper's solve and IK + spline: a table, a figure, a finding per lever."""
    input:
        errors="results/{trial}/metrics/errors.tsv",
    output:
        table=report(
            "results/{trial}/ablation/ablation.tsv",
            caption="../../report/ablation_table.rst",
            category="{trial}",
            subcategory="6 Beyond the paper: the levers",
            labels={"trial": "{trial}", "item": "ablation.tsv"},
        ),
        findings=report(
            "results/{trial}/ablation/findings.tsv",
            caption="../../report/ablation_findings.rst",
            category="{trial}",
            subcategory="6 Beyond the paper: the levers",
            labels={"trial": "{trial}", "item": "findings per lever"},
        ),
        figure=report(
            "results/{trial}/figures/ablation.png",
            caption="../../report/ablation.rst",
            category="{trial}",
            subcategory="6 Beyond the paper: the levers",
            labels={"trial": "{trial}", "item": "ablation figure"},
        ),
        figure_svg="results/{trial}/figures/ablation.svg",
    log:
        "results/{trial}/logs/ablation.log",
    benchmark:
        "results/{trial}/benchmarks/ablation.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        trial="{trial}",
        variants=lambda w: ablation_variants(w.trial),
        objectives=(config["grid"].get("ablation") or {}).get("objectives", []),
        inits=(config["grid"].get("ablation") or {}).get("inits", []),
        code=script_code("ablation"),
    script:
        "../scripts/ablation.py"


rule trajectory_figures:
    """Fig. 3 (marker residuals, 100 Hz) and Figs. 7-9 (joint torques, 100 Hz and the low rate)."""
    input:
        unpack(trajectory_figure_inputs),
    output:
        **figure_outputs(TRAJECTORY_FIGURES),
    log:
        "results/{trial}/logs/trajectory_figures.log",
    benchmark:
        "results/{trial}/benchmarks/trajectory_figures.tsv"
    priority: 200  # as soon as its few solves are done, beside the rest of the grid
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trial="{trial}",
        rates=config["grid"]["rates"],
        code=script_code("trajectory_figures"),
    script:
        "../scripts/trajectory_figures.py"


rule figures:
    """Figs. 4-6 (errors against rate, per node), solver effort, the findings, torque smoothness."""
    input:
        unpack(figure_inputs),
    output:
        **grid_figure_outputs(),
    log:
        "results/{trial}/logs/figures.log",
    benchmark:
        "results/{trial}/benchmarks/figures.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trial="{trial}",
        rates=config["grid"]["rates"],
        # what the trial's data are, for the findings (synthetic, or the recording's format and file)
        data=lambda w: {k: trial_entry(w.trial).get(k) for k in ("file", "format", "truth")},
        code=script_code("figures"),
    script:
        "../scripts/figures.py"


rule truth_figure:
    """With a truth file: the joint centres' and the segments' orientation errors against the truth, per rate."""
    input:
        errors="results/{trial}/metrics/errors.tsv",
    output:
        **figure_outputs(TRUTH_FIGURES),
    log:
        "results/{trial}/logs/truth_figure.log",
    benchmark:
        "results/{trial}/benchmarks/truth_figure.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        trial="{trial}",
        code=script_code("truth_figure"),
    script:
        "../scripts/truth_figure.py"


rule summary:
    """All trials' grid tables in one: results/summary.tsv."""
    input:
        expand("results/{trial}/metrics/errors.tsv", trial=TRIALS),
    output:
        report(
            "results/summary.tsv",
            caption="../../report/summary.rst",
            category="Across trials",
            labels={"item": "summary.tsv"},
        ),
    log:
        "results/logs/summary.log",
    benchmark:
        "results/benchmarks/summary.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        code=script_code("summary"),
    script:
        "../scripts/summary.py"


rule animation:
    """The motion as a stick figure, one frame per node: an HTML player the report shows in place."""
    input:
        full=f"{animation_full_dir()}/trajectory.tsv",
        low=f"{solve_dir('{trial}', *ANIMATION_KEY)}/trajectory.tsv",
        baseline="results/{trial}/baseline/ik_spline.tsv",
        clean="results/{trial}/markers_clean.tsv",
        model="results/{trial}/model.json",
        truth=lambda w: trial_entry(w.trial).get("truth") or [],
    output:
        html=report(
            "results/{trial}/figures/animation.html",
            caption="../../report/animation.rst",
            category="{trial}",
            subcategory="5 Figures",
            labels={"trial": "{trial}", "figure": "animation of the motion"},
        ),
    log:
        "results/{trial}/logs/animation.log",
    benchmark:
        "results/{trial}/benchmarks/animation.tsv"
    priority: 200  # its two solves come early (the torque figures read them); draw it meanwhile
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1500,
        runtime=5,
    params:
        trial="{trial}",
        rate=ANIMATION_KEY[2],
        full_experiment=ANIMATION_FULL,
        code=script_code("animation"),
    script:
        "../scripts/animation.py"


rule benchmark:
    """The benchmark set over its cases and methods: accuracy, goals, levers, findings, calibration."""
    input:
        errors=[f"results/{t}/metrics/errors.tsv" for t in BENCH_TRIALS],
        findings=[f"results/{t}/findings.tsv" for t in BENCH_TRIALS],
        calibration=[f"results/{t}/calibration.json" for t in BENCH_TRIALS],
        ablation=[f"results/{t}/ablation/findings.tsv" for t in BENCH_TRIALS if has_ablation(t)],
        truths=[f"{BENCH_DATA}/{c}_calibration.truth.tsv" for c in BENCH_CASES],
    output:
        **benchmark_outputs(),
    log:
        "results/benchmark/logs/benchmark.log",
    benchmark:
        "results/benchmark/benchmarks/benchmark.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trials=list(BENCH_TRIALS),
        ablation_trials=[t for t in BENCH_TRIALS if has_ablation(t)],
        cases={t: case_of(t) for t in BENCH_TRIALS},
        case_names=BENCH_CASES,
        methods=BENCHMARK["methods"] if BENCHMARK else [],
        controls=[c for c in BENCH_CASES if c.startswith("control")],
        low_rate=BENCHMARK["low_rate"] if BENCHMARK else 12,
        seed=BENCHMARK["seed"] if BENCHMARK else 0,
        data=BENCH_DATA,
        code=script_code("benchmark"),
    script:
        "../scripts/benchmark.py"


rule angles:
    """ISB joint angles (deg), rates (deg/s) and torques (N m) of the IK, the marker fit, the
    baseline and every solve of the trial's grid: one tidy table per trial and one per solve."""
    input:
        model="results/{trial}/model.json",
        ik="results/{trial}/ik.tsv",
        marker_fit="results/{trial}/marker_fit/trajectory.tsv",
        baseline="results/{trial}/baseline/ik_spline.tsv",
        trajectories=[f"{solve_dir('{trial}', *k)}/trajectory.tsv" for k in grid_keys()],
    output:
        table=report(
            "results/{trial}/angles.tsv",
            caption="../../report/angles.rst",
            category="{trial}",
            subcategory="7 Joint angles",
            labels={"trial": "{trial}", "item": "angles.tsv (ISB joint angles and torques)"},
        ),
        record="results/{trial}/angles.json",
        solves=[f"{solve_dir('{trial}', *k)}/angles.tsv" for k in grid_keys()],
    log:
        "results/{trial}/logs/angles.log",
    benchmark:
        "results/{trial}/benchmarks/angles.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        trial="{trial}",
        # the keys the script reads (another key's change, a solver's or a start's, reruns nothing)
        trial_config=lambda w: {
            k: v
            for k, v in config["trials"][w.trial].items()
            if k in ("file", "format", "vertical", "forward", "side", "thorax")
        },
        solves=grid_keys(),
        code=script_code("angles"),
    script:
        "../scripts/angles.py"


rule angles_figure:
    """The trial's joint angles and torques over time: IK, the marker fit and min. torque change."""
    input:
        table="results/{trial}/angles.tsv",
        record="results/{trial}/angles.json",
    output:
        png=report(
            "results/{trial}/figures/angles.png",
            caption="../../report/angles_figure.rst",
            category="{trial}",
            subcategory="7 Joint angles",
            labels={"trial": "{trial}", "item": "joint angles and torques"},
        ),
    log:
        "results/{trial}/logs/angles_figure.log",
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        trial="{trial}",
        preferred=[
            f"min_torque_change/linear/n{n}"
            for n in sorted({min(GRID["rates"]), figure_rates(GRID["rates"])[1]})
        ],
        code=script_code("angles_figure"),
    script:
        "../scripts/angles_figure.py"


rule export:
    """OpenSim .mot (angles) and .sto (torques), a .trc of the model's markers and .csv angle
    tables of the trial's chosen results (trials.<trial>.export)."""
    input:
        model="results/{trial}/model.json",
        angles="results/{trial}/angles.tsv",
        trajectories=lambda w: [result_sources(w.trial)[s] for s in export_sources(w.trial)],
    output:
        dir=directory("results/{trial}/export"),
    log:
        "results/{trial}/logs/export.log",
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        trial="{trial}",
        sources=lambda w: export_sources(w.trial),
        formats=lambda w: export_formats(w.trial),
        code=script_code("export"),
    script:
        "../scripts/export.py"


rule reference:
    """armocap's joint angles against the lab's own (trials.<trial>.reference): per result and
    joint the correlation, RMS difference and mean offset; a figure of the IK's."""
    input:
        angles="results/{trial}/angles.tsv",
        reference=lambda w: config["trials"][w.trial]["reference"]["file"],
        # zero: static poses the model in the static trial (its thorax as the angles' own)
        model=lambda w: zero_static_input(w, "results/{trial}/model.json"),
        angles_record=lambda w: zero_static_input(w, "results/{trial}/angles.json"),
        static=lambda w: zero_static_input(w, config["trials"][w.trial].get("static", {}).get("file")),
        calibration=lambda w: zero_static_input(w, calibrated_shoulder_input(w)),
    output:
        comparison=report(
            "results/{trial}/reference/comparison.tsv",
            caption="../../report/reference.rst",
            category="{trial}",
            subcategory="7 Joint angles",
            labels={"trial": "{trial}", "item": "reference/comparison.tsv (against the lab's angles)"},
        ),
        angles="results/{trial}/reference/angles.tsv",
        record="results/{trial}/reference/reference.json",
        png=report(
            "results/{trial}/figures/reference.png",
            caption="../../report/reference_figure.rst",
            category="{trial}",
            subcategory="7 Joint angles",
            labels={"trial": "{trial}", "item": "joint angles against the lab's"},
        ),
    log:
        "results/{trial}/logs/reference.log",
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        trial="{trial}",
        trial_config=lambda w: config["trials"][w.trial],
        reference=lambda w: config["trials"][w.trial]["reference"],
        code=script_code("reference"),
    script:
        "../scripts/reference.py"


rule study:
    """The study: one row per trial (marker RMS in mm, solves, errors against the truth, the elbow
    against the lab's angles) and error against rate across trials (median, IQR)."""
    input:
        ik=expand("results/{trial}/ik.tsv", trial=STUDY_TRIALS),
        marker_fit=expand("results/{trial}/marker_fit/trajectory.tsv", trial=STUDY_TRIALS),
        marker_fit_stats=expand("results/{trial}/marker_fit/stats.json", trial=STUDY_TRIALS),
        errors=expand("results/{trial}/metrics/errors.tsv", trial=STUDY_TRIALS),
        references=[f"results/{t}/reference/comparison.tsv" for t in STUDY_TRIALS if has_reference(t)],
    output:
        table=report(
            "results/study.tsv",
            caption="../../report/study.rst",
            category="Study",
            labels={"item": "study.tsv (one row per trial)"},
        ),
        rates=report(
            "results/study_rates.tsv",
            caption="../../report/study_rates.rst",
            category="Study",
            labels={"item": "study_rates.tsv (error against rate across trials)"},
        ),
        png=report(
            "results/figures/study.png",
            caption="../../report/study_figure.rst",
            category="Study",
            labels={"item": "the study at a glance"},
        ),
    log:
        "results/logs/study.log",
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        trials=STUDY_TRIALS,
        subjects={t: STUDY.subject_of.get(t, "") for t in STUDY_TRIALS},
        entries={t: {"side": config["trials"][t].get("side") or "right"} for t in STUDY_TRIALS},
        with_reference=[t for t in STUDY_TRIALS if has_reference(t)],
        truth_solve=["min_torque_change", "linear", min(GRID["rates"])],
        code=script_code("study"),
    script:
        "../scripts/study.py"

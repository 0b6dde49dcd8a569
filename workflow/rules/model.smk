# Model: personalisation from frame 0, inverse kinematics, mechanics verification.


rule personalise:
    """The personalised arm (geometry from frame 0 or the calibration, inertia from de Leva 1996): model.json."""
    input:
        clean="results/{trial}/markers_clean.tsv",
        summary="results/{trial}/cleaning.json",
        calibration=calibration_input,
    output:
        model="results/{trial}/model.json",
    log:
        "results/{trial}/logs/personalise.log",
    benchmark:
        "results/{trial}/benchmarks/personalise.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        trial="{trial}",
        entry=lambda w: trial_entry(w.trial),
        code=script_code("personalise"),
    script:
        "../scripts/personalise.py"


rule task:
    """The task's wheel: the configured circle, or a circle fit of the hand's path: task.json."""
    input:
        clean="results/{trial}/markers_clean.tsv",
    output:
        task=report(
            "results/{trial}/task.json",
            caption="../../report/task.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "the wheel (task.json)"},
        ),
    log:
        "results/{trial}/logs/task.log",
    benchmark:
        "results/{trial}/benchmarks/task.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        trial="{trial}",
        entry=lambda w: trial_entry(w.trial),
        code=script_code("task"),
    script:
        "../scripts/task.py"


rule stages:
    """The per-stage NLP Functions of the trial's mechanics compiled to C (same values, faster)."""
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
    output:
        stages=directory("results/{trial}/stages"),
    log:
        "results/{trial}/logs/stages.log",
    benchmark:
        "results/{trial}/benchmarks/stages.tsv"
    priority: 300  # every marker fit and solve waits for it: start it first
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        trial="{trial}",
        compile=config["compile"],
        code=script_code("stages"),
    script:
        "../scripts/stages.py"


rule ik:
    """Inverse kinematics: per clean frame the admissible pose closest to the markers: ik.tsv."""
    input:
        clean="results/{trial}/markers_clean.tsv",
        model="results/{trial}/model.json",
    output:
        table="results/{trial}/ik.tsv",
    log:
        "results/{trial}/logs/ik.log",
    benchmark:
        "results/{trial}/benchmarks/ik.tsv"
    priority: 300  # the marker fits wait for it
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        trial="{trial}",
        fit_filled=lambda w: trial_fit_filled(w.trial),
        code=script_code("ik"),
    script:
        "../scripts/ik.py"


rule verify_mechanics:
    """The integrator's checks on the personalised arm: conservation, constraints, order 2."""
    input:
        model="results/{trial}/model.json",
    output:
        free="results/{trial}/checks/free_motion.tsv",
        gravity="results/{trial}/checks/free_motion_gravity.tsv",
        series="results/{trial}/checks/energy_momentum.tsv",
        convergence="results/{trial}/checks/convergence.tsv",
        model_summary=report(
            "results/{trial}/checks/model_summary.tsv",
            caption="../../report/model_json.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "model (table)"},
        ),
        summary=report(
            "results/{trial}/checks/mechanics.json",
            caption="../../report/checks_summary.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "mechanics checks (summary)"},
        ),
        energy_png=report(
            "results/{trial}/checks/energy.png",
            caption="../../report/checks_energy.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "energy error"},
        ),
        energy_svg="results/{trial}/checks/energy.svg",
        momentum_png=report(
            "results/{trial}/checks/momentum.png",
            caption="../../report/checks_momentum.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "angular momentum drift"},
        ),
        momentum_svg="results/{trial}/checks/momentum.svg",
        constraints_png=report(
            "results/{trial}/checks/constraints.png",
            caption="../../report/checks_constraints.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "constraints and DEL residual"},
        ),
        constraints_svg="results/{trial}/checks/constraints.svg",
        convergence_png=report(
            "results/{trial}/checks/convergence.png",
            caption="../../report/checks_convergence.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "order of convergence"},
        ),
        convergence_svg="results/{trial}/checks/convergence.svg",
        moving_series="results/{trial}/checks/moving_base.tsv",
        moving_summary=report(
            "results/{trial}/checks/moving_base.json",
            caption="../../report/checks_moving_base_summary.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "moving shoulder checks (summary)"},
        ),
        moving_png=report(
            "results/{trial}/checks/moving_base.png",
            caption="../../report/checks_moving_base.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "moving shoulder checks"},
        ),
        moving_svg="results/{trial}/checks/moving_base.svg",
    log:
        "results/{trial}/logs/verify_mechanics.log",
    benchmark:
        "results/{trial}/benchmarks/verify_mechanics.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trial="{trial}",
        seed=config["mechanics_checks"]["seed"],
        duration=config["mechanics_checks"]["duration"],
        h=config["mechanics_checks"]["h"],
        code=script_code("verify_mechanics"),
    script:
        "../scripts/verify_mechanics.py"


rule calibrate:
    """The calibration stage: every joint centre and axis with its method, uncertainty and
    evidence, and the optimised personalisation's MAP geometry: calibration.json."""
    input:
        raw=raw_file,
        static=static_file,
        calibration=calibration_file,
    output:
        calibration=report(
            "results/{trial}/calibration.json",
            caption="../../report/calibration.rst",
            category="{trial}",
            subcategory="2 Model and mechanics checks",
            labels={"trial": "{trial}", "item": "calibration (calibration.json)"},
        ),
    log:
        "results/{trial}/logs/calibrate.log",
    benchmark:
        "results/{trial}/benchmarks/calibrate.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trial="{trial}",
        entry=lambda w: calibration_entry(w.trial),
        cleaning=lambda w: clean_settings(w.trial),
        settings=config["calibration"],
        code=script_code("calibrate"),
    script:
        "../scripts/calibrate.py"


rule calibrate_subject:
    """The calibration stage once for a subject (subjects.<subject>): the joint centres and axes
    that every trial of the subject without a calibration entry of its own shares. Its frames,
    marker set and cleaning are those of the subject's first trial in sorted order; no trial's
    own first pose is in it (each trial's personalisation places the arm itself)."""
    input:
        raw=subject_recording("raw"),
        static=subject_recording("static"),
        calibration=subject_recording("calibration"),
    output:
        calibration=report(
            "results/subjects/{subject}/calibration.json",
            caption="../../report/calibration.rst",
            category="subject {subject}",
            subcategory="2 Model and mechanics checks",
            labels={"subject": "{subject}", "item": "calibration (calibration.json)"},
        ),
    log:
        "results/subjects/{subject}/logs/calibrate.log",
    benchmark:
        "results/subjects/{subject}/benchmarks/calibrate.tsv"
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trial=subject_trial,
        subject="{subject}",
        trials=lambda w: SUBJECT_CALIBRATIONS[w.subject]["trials"],
        entry=lambda w: subject_calibration_entry(w.subject),
        cleaning=lambda w: clean_settings(subject_trial(w)),
        settings=config["calibration"],
        code=script_code("calibrate"),
    script:
        "../scripts/calibrate.py"

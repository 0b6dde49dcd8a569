# Optimal control: the marker fit that derives epsilon, then one job per grid solve. With
# ocp.horizon a long window is split into overlapping horizons (docs/method.md#windowed-horizons):
# each window's marker fit and solves are jobs of their own, and the trial's marker fit and solves
# stitch them (the checkpoint horizons tells the DAG how many windows a trial has).


checkpoint horizons:
    """The trial's horizons under ocp.horizon: one, or overlapping windows of at most max_nodes."""
    input:
        clean="results/{trial}/markers_clean.tsv",
    output:
        "results/{trial}/horizons.json",
    log:
        "results/{trial}/logs/horizons.log",
    conda:
        ARMOCAP_ENV
    params:
        trial="{trial}",
        horizon=config["ocp"]["horizon"],
        code=script_code("horizons"),
    script:
        "../scripts/horizons.py"


rule marker_fit:
    """Paper 3.2.1: minimise the marker residuals under the equations of motion; gives epsilon."""
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        horizons=horizons_input,
        window_trajectories=window_files("marker_fit", "trajectory.tsv"),
        window_stats=window_files("marker_fit", "stats.json"),
    output:
        trajectory="results/{trial}/marker_fit/trajectory.tsv",
        stats="results/{trial}/marker_fit/stats.json",
    log:
        "results/{trial}/logs/marker_fit.log",
    benchmark:
        "results/{trial}/benchmarks/marker_fit.tsv"
    priority: 250  # the grid's solves wait for it
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        trial="{trial}",
        fit_filled=lambda w: trial_fit_filled(w.trial),
        start=lambda w: start_of(w.trial),
        levers=lambda w: lever_params(w.trial),
        custom_weights=custom_weights(),
        ocp=ocp_params(),
        solver=active_solver(),
        code=script_code("marker_fit"),
    script:
        "../scripts/marker_fit.py"


use rule marker_fit as marker_fit_window with:
    # One window of a windowed trial's marker fit (docs/method.md#windowed-horizons).
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        horizons="results/{trial}/horizons.json",
    output:
        trajectory="results/{trial}/marker_fit/windows/w{window}/trajectory.tsv",
        stats="results/{trial}/marker_fit/windows/w{window}/stats.json",
    log:
        "results/{trial}/logs/marker_fit/w{window}.log",
    benchmark:
        "results/{trial}/benchmarks/marker_fit/w{window}.tsv"


use rule marker_fit as marker_fit_variant with:
    # A variant's own marker fit (its levers: contact, weights, marker set) and so its epsilon.
    output:
        trajectory="results/{trial}/variants/{variant}/marker_fit/trajectory.tsv",
        stats="results/{trial}/variants/{variant}/marker_fit/stats.json",
    log:
        "results/{trial}/logs/variants/{variant}/marker_fit.log",
    benchmark:
        "results/{trial}/benchmarks/variants/{variant}/marker_fit.tsv"
    params:
        trial="{trial}",
        fit_filled=lambda w: trial_fit_filled(w.trial),
        start=lambda w: start_of(w.trial),
        levers=lambda w: lever_params(w.trial, w.variant),
        custom_weights=custom_weights(),
        ocp=ocp_params(),
        solver=active_solver(),
        code=script_code("marker_fit"),


use rule marker_fit_variant as marker_fit_variant_window with:
    # One window of a variant's windowed marker fit.
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        horizons="results/{trial}/horizons.json",
    output:
        trajectory="results/{trial}/variants/{variant}/marker_fit/windows/w{window}/trajectory.tsv",
        stats="results/{trial}/variants/{variant}/marker_fit/windows/w{window}/stats.json",
    log:
        "results/{trial}/logs/variants/{variant}/marker_fit/w{window}.log",
    benchmark:
        "results/{trial}/benchmarks/variants/{variant}/marker_fit/w{window}.tsv"


rule solve:
    """One DMOCC solve of the grid: objective x initial guess x measurement rate n."""
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        marker_fit="results/{trial}/marker_fit/stats.json",
        horizons=horizons_input,
        window_trajectories=window_files("solve", "trajectory.tsv"),
        window_stats=window_files("solve", "stats.json"),
    output:
        trajectory=solve_output("trajectory.tsv"),
        stats=solve_output("stats.json"),
    log:
        "results/{trial}/logs/solves/{objective}_{init}_n{rate}.log",
    benchmark:
        "results/{trial}/benchmarks/solves/{objective}_{init}_n{rate}.tsv"
    priority: solve_priority
    conda:
        ARMOCAP_ENV
    threads: 1
    resources:
        mem_mb=2000,
        # minutes, for a cluster: the wall-time budget plus 2; without a budget (the default,
        # max_wall_time null: max_iter ends every solve) a fixed 30, far above the slowest
        # solve of the shipped grid (seconds) yet short enough to catch a hung job
        runtime=lambda wildcards: (
            30
            if config["solver"]["max_wall_time"] is None
            else max(2, int(config["solver"]["max_wall_time"] / 60) + 2)
        ),
    params:
        trial="{trial}",
        fit_filled=lambda w: trial_fit_filled(w.trial),
        start=lambda w: start_of(w.trial),
        levers=lambda w: lever_params(w.trial),
        ocp=ocp_params(),
        solver=active_solver(),
        code=script_code("solve"),
    script:
        "../scripts/solve.py"


use rule solve as solve_window with:
    # One window of a windowed trial's solve, against the same window's marker fit.
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        marker_fit="results/{trial}/marker_fit/windows/w{window}/stats.json",
        horizons="results/{trial}/horizons.json",
    output:
        trajectory=solve_output("trajectory.tsv", window="{window}"),
        stats=solve_output("stats.json", window="{window}"),
    log:
        "results/{trial}/logs/solves/{objective}_{init}_n{rate}_w{window}.log",
    benchmark:
        "results/{trial}/benchmarks/solves/{objective}_{init}_n{rate}_w{window}.tsv"


use rule solve as solve_variant with:
    # One solve of a variant, against its own marker fit's epsilon and weights.
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        marker_fit="results/{trial}/variants/{variant}/marker_fit/stats.json",
        horizons=horizons_input,
        window_trajectories=window_files("solve", "trajectory.tsv"),
        window_stats=window_files("solve", "stats.json"),
    output:
        trajectory=solve_output("trajectory.tsv", "{variant}"),
        stats=solve_output("stats.json", "{variant}"),
    log:
        "results/{trial}/logs/variants/{variant}/solves/{objective}_{init}_n{rate}.log",
    benchmark:
        "results/{trial}/benchmarks/variants/{variant}/solves/{objective}_{init}_n{rate}.tsv"
    params:
        trial="{trial}",
        fit_filled=lambda w: trial_fit_filled(w.trial),
        start=lambda w: start_of(w.trial),
        levers=lambda w: lever_params(w.trial, w.variant),
        ocp=ocp_params(),
        solver=active_solver(),
        code=script_code("solve"),


use rule solve_variant as solve_variant_window with:
    # One window of a variant's windowed solve, against the same window of its marker fit.
    input:
        model="results/{trial}/model.json",
        clean="results/{trial}/markers_clean.tsv",
        ik="results/{trial}/ik.tsv",
        task=lambda w: task_input(w),
        stages="results/{trial}/stages",
        marker_fit="results/{trial}/variants/{variant}/marker_fit/windows/w{window}/stats.json",
        horizons="results/{trial}/horizons.json",
    output:
        trajectory=solve_output("trajectory.tsv", "{variant}", "{window}"),
        stats=solve_output("stats.json", "{variant}", "{window}"),
    log:
        "results/{trial}/logs/variants/{variant}/solves/{objective}_{init}_n{rate}_w{window}.log",
    benchmark:
        "results/{trial}/benchmarks/variants/{variant}/solves/{objective}_{init}_n{rate}_w{window}.tsv"

# Parameter sweep (paper section VII): the stage rules again, under Paramspace-style paths
# (p_transfer~0.5/k_boot~300/grid~20) with the swept values as params, then one summary figure
# of the early-error advantage.


# The swept values: path wildcards of the sweep rules only.
wildcard_constraints:
    k_boot=r"\d+",
    grid=r"\d+",
    p_transfer=r"[0-9.]+",


use rule explore as sweep_explore with:
    output:
        run=SWEEP.explore(),
    log:
        L.log_of(SWEEP.explore()),
    params:
        **SWEEP.point_params("k_boot", "grid_cells"),


use rule transfer_bins as sweep_transfer_bins with:
    input:
        source=SWEEP.explore(),
    output:
        bins=SWEEP.transfer(),
    log:
        L.log_of(SWEEP.transfer()),
    params:
        **SWEEP.point_params("grid_cells"),


use rule reuse_babbling as sweep_reuse_babbling with:
    input:
        bins=SWEEP.bins_of,
    output:
        run=SWEEP.reuse(),
    log:
        L.log_of(SWEEP.reuse()),
    wildcard_constraints:
        pair=_alternation(SWEEP.pairs),
    params:
        **SWEEP.point_params("k_boot", "p_transfer", "grid_cells"),
        task=SWEEP.target_task,


use rule evaluate_explore as sweep_evaluate_explore with:
    input:
        run=SWEEP.explore(),
    output:
        evaluation=SWEEP.evaluate_explore(),
    log:
        L.log_of(SWEEP.evaluate_explore()),
    params:
        task=lambda w: E.task_json[w.simtask],


use rule evaluate_explore as sweep_evaluate_reuse with:
    input:
        run=SWEEP.reuse(),
    output:
        evaluation=SWEEP.evaluate_reuse(),
    log:
        L.log_of(SWEEP.evaluate_reuse()),
    wildcard_constraints:
        pair=_alternation(SWEEP.pairs),
    params:
        task=SWEEP.target_task,
        expect_seed=lambda w: E.expect_seed_args("reuse", None, w.rep),  # computed, never recorded


rule sweep_summary:
    input:
        **SWEEP.eval_inputs(),
    output:
        png=report(
            L.sweep_summary("png"),
            caption="../report/sweep.rst",
            category="Parameter sweep",
        ),
        svg=L.sweep_summary("svg"),
        provenance=L.sweep_summary("provenance.json"),
        table=L.sweep_summary("csv"),
    log:
        L.log("sweep", "sweep_summary"),
    conda:
        "../envs/reuse.yaml"
    params:
        **E.style_params(),
        **E.figure_stage_params(),
        config_hash=SWEEP.config_hash(),
        reuse_labels=SWEEP.reuse_labels(),
        explore_labels=SWEEP.explore_labels(),
        window=E.plots["early_window"],
    script:
        "../scripts/sweep_summary.py"

# EXPLORE (docs/method.md section 1): one run per simulated task and repetition. Hardware
# tasks have no job here: their recorded run files are inputs (Layout.explore_run).


# Priority (also of TRANSFER and REUSE): the runs are the long jobs and start the chains
# explore -> transfer -> reuse, so they go first and the short evaluations and figures fill in
# and come last; by default Snakemake prefers jobs with large inputs, which put explorations last.
rule explore:
    output:
        run=L.explore("{simtask}", "{rep}"),
    log:
        L.log_of(L.explore("{simtask}", "{rep}")),
    priority: 2
    conda:
        "../envs/reuse.yaml"
    params:
        **E.exploration_params(),
        task=lambda w: E.task_json[w.simtask],
        seed=lambda w: E.explore_seed(w.rep),
        learner=E.learner,
        stage_hash=E.stage_hash["explore"],
    shell:
        "python -m reuse explore --task {params.task:q} --seed {params.seed:q} --n {params.n:q}"
        " --k-boot {params.k_boot:q} --p-goal {params.p_goal:q} --p-random {params.p_random:q}"
        " --grid-cells {params.grid_cells:q} --saliency-cells {params.saliency_cells:q}"
        " {params.learner:q} --out {output.run:q} > {log:q} 2>&1"

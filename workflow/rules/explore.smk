# EXPLORE (docs/method.md section 1): one run per simulated task and repetition. Hardware tasks have no
# job here: their recorded run files are inputs (see explore_run in common.smk).


rule explore:
    output:
        run="data/explore/{simtask}/rep{rep}.parquet",
    log:
        "data/logs/explore/{simtask}/rep{rep}.log",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[w.simtask],
        seed=explore_seed,
        n=N,
        k_boot=config["explore"]["k_boot"],
        p_goal=config["explore"]["p_goal"],
        p_random=config["explore"]["p_random"],
        grid_cells=config["grid"]["cells"],
        saliency_cells=config["grid"]["saliency_cells"],
        learner=learner_flags(),
        code=CODE["explore"],
    shell:
        "python -m reuse explore --task {params.task:q} --seed {params.seed} --n {params.n}"
        " --k-boot {params.k_boot} --p-goal {params.p_goal} --p-random {params.p_random}"
        " --grid-cells {params.grid_cells} --saliency-cells {params.saliency_cells}"
        " {params.learner} --out {output.run} > {log} 2>&1"

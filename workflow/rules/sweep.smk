# Parameter sweep (paper section VII): the same four stages under Paramspace-style paths
# (p_transfer~0.5/k_boot~300/grid~20), then one summary figure of the early-error advantage.


rule sweep_explore:
    output:
        run=f"data/sweep/explore/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    log:
        f"data/logs/sweep/explore/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.log",
    wildcard_constraints:
        k_boot=r"\d+",
        grid=r"\d+",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[w.simtask],
        seed=explore_seed,
        n=N,
        k_boot=lambda w: int(w.k_boot),
        p_goal=config["explore"]["p_goal"],
        p_random=config["explore"]["p_random"],
        grid_cells=lambda w: int(w.grid),
        saliency_cells=config["grid"]["saliency_cells"],
        learner=learner_flags(),
        code=CODE["explore"],
    shell:
        "python -m reuse explore --task {params.task:q} --seed {params.seed} --n {params.n}"
        " --k-boot {params.k_boot} --p-goal {params.p_goal} --p-random {params.p_random}"
        " --grid-cells {params.grid_cells} --saliency-cells {params.saliency_cells}"
        " {params.learner} --out {output.run} > {log} 2>&1"


rule sweep_transfer_bins:
    input:
        source=f"data/sweep/explore/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    output:
        bins=f"data/sweep/transfer/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    log:
        f"data/logs/sweep/transfer/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.log",
    wildcard_constraints:
        k_boot=r"\d+",
        grid=r"\d+",
    conda:
        "../envs/reuse.yaml"
    params:
        grid_cells=lambda w: int(w.grid),
        saliency_cells=config["grid"]["saliency_cells"],
        code=CODE["transfer"],
    shell:
        "python -m reuse transfer --source {input.source} --grid-cells {params.grid_cells}"
        " --saliency-cells {params.saliency_cells} --out {output.bins} > {log} 2>&1"


rule sweep_reuse_babbling:
    input:
        bins=lambda w: f"data/sweep/transfer/{SWEEP_PAIR[w.pair]['source']}/k_boot~{w.k_boot}/grid~{w.grid}/rep{w.rep}.parquet",
    output:
        run=f"data/sweep/reuse/{{pair}}/{SWEEP_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    log:
        f"data/logs/sweep/reuse/{{pair}}/{SWEEP_SPACE.wildcard_pattern}/rep{{rep}}.log",
    wildcard_constraints:
        pair=_alternation(SWEEP_PAIRS),
        p_transfer=r"[0-9.]+",
        k_boot=r"\d+",
        grid=r"\d+",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[SWEEP_PAIR[w.pair]["target"]],
        seed=reuse_seed,
        n=N,
        k_boot=lambda w: int(w.k_boot),
        p_goal=config["explore"]["p_goal"],
        p_random=config["explore"]["p_random"],
        p_transfer=lambda w: float(w.p_transfer),
        grid_cells=lambda w: int(w.grid),
        saliency_cells=config["grid"]["saliency_cells"],
        learner=learner_flags(),
        code=CODE["reuse"],
    shell:
        "python -m reuse reuse --task {params.task:q} --bins {input.bins} --seed {params.seed}"
        " --n {params.n} --k-boot {params.k_boot} --p-goal {params.p_goal}"
        " --p-random {params.p_random} --p-transfer {params.p_transfer}"
        " --grid-cells {params.grid_cells} --saliency-cells {params.saliency_cells}"
        " {params.learner} --out {output.run} > {log} 2>&1"


rule sweep_evaluate_explore:
    input:
        run=f"data/sweep/explore/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    output:
        evaluation=f"data/sweep/evaluate/explore/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    log:
        f"data/logs/sweep/evaluate/explore/{{simtask}}/{SWEEP_EXPLORE_SPACE.wildcard_pattern}/rep{{rep}}.log",
    wildcard_constraints:
        k_boot=r"\d+",
        grid=r"\d+",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[w.simtask],
        evaluation=evaluation_flags(),
        code=CODE["evaluate"],
    shell:
        "python -m reuse evaluate --task {params.task:q} --run {input.run}"
        " {params.evaluation}"
        " --out {output.evaluation} > {log} 2>&1"


rule sweep_evaluate_reuse:
    input:
        run=f"data/sweep/reuse/{{pair}}/{SWEEP_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    output:
        evaluation=f"data/sweep/evaluate/reuse/{{pair}}/{SWEEP_SPACE.wildcard_pattern}/rep{{rep}}.parquet",
    log:
        f"data/logs/sweep/evaluate/reuse/{{pair}}/{SWEEP_SPACE.wildcard_pattern}/rep{{rep}}.log",
    wildcard_constraints:
        pair=_alternation(SWEEP_PAIRS),
        p_transfer=r"[0-9.]+",
        k_boot=r"\d+",
        grid=r"\d+",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[SWEEP_PAIR[w.pair]["target"]],
        evaluation=evaluation_flags(),
        code=CODE["evaluate"],
    shell:
        "python -m reuse evaluate --task {params.task:q} --run {input.run}"
        " {params.evaluation}"
        " --out {output.evaluation} > {log} 2>&1"


rule sweep_summary:
    input:
        **sweep_eval_inputs(),
    output:
        png=report(
            "data/sweep/plots/sweep_summary.png",
            caption="../report/sweep.rst",
            category="Parameter sweep",
        ),
        svg="data/sweep/plots/sweep_summary.svg",
        provenance="data/sweep/plots/sweep_summary.provenance.json",
        table="data/sweep/plots/sweep_summary.csv",
    log:
        "data/logs/sweep/sweep_summary.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **style_params(),
        config_hash=sweep_config_hash(),
        code=CODE["plots"],
        code_all=figure_code_version(),
        stage_code=stage_code_json(),
        reuse_labels=sweep_reuse_labels(),
        explore_labels=sweep_explore_labels(),
        window=PLOTS["early_window"],
    script:
        "../scripts/sweep_summary.py"

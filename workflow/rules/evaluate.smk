# Nearest-neighbour evaluation (docs/method.md section 5): e(t) and coverage of every run.


rule evaluate_explore:
    input:
        run=lambda w: explore_run(w.task, w.rep),
    output:
        evaluation="data/evaluate/explore/{task}/rep{rep}.parquet",
    log:
        "data/logs/evaluate/explore/{task}/rep{rep}.log",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[w.task],
        evaluation=evaluation_flags(),
        code=CODE["evaluate"],
    shell:
        "python -m reuse evaluate --task {params.task:q} --run {input.run}"
        " {params.evaluation}"
        " --out {output.evaluation} > {log} 2>&1"


rule evaluate_reuse:
    input:
        run=lambda w: reuse_run(w.pair, w.rep),
    output:
        evaluation="data/evaluate/reuse/{pair}/rep{rep}.parquet",
    log:
        "data/logs/evaluate/reuse/{pair}/rep{rep}.log",
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: TASK_JSON[PAIR[w.pair]["target"]],
        evaluation=evaluation_flags(),
        code=CODE["evaluate"],
    shell:
        "python -m reuse evaluate --task {params.task:q} --run {input.run}"
        " {params.evaluation}"
        " --out {output.evaluation} > {log} 2>&1"

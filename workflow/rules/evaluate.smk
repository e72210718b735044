# Nearest-neighbour evaluation (docs/method.md section 5): e(t) and coverage of every run.


rule evaluate_explore:
    input:
        run=lambda w: L.explore_run(w.task, w.rep),
    output:
        evaluation=L.evaluate("explore", "{task}", "{rep}"),
    log:
        L.log_of(L.evaluate("explore", "{task}", "{rep}")),
    priority: 3
    conda:
        "../envs/reuse.yaml"
    params:
        task=lambda w: E.task_json[w.task],
        evaluation=E.evaluation,
        stage_hash=E.stage_hash["evaluate"],
        # the sweep's and the experiments' copies (no `task` wildcard) read simulated runs
        expect_seed=lambda w: E.expect_seed_args("explore", w.get("task"), w.rep),
    shell:
        "python -m reuse evaluate --task {params.task:q} --run {input.run:q}"
        " {params.evaluation:q} {params.expect_seed:q}"
        " --out {output.evaluation:q} > {log:q} 2>&1"


use rule evaluate_explore as evaluate_reuse with:
    input:
        run=lambda w: L.reuse_run(w.pair, w.rep),
    output:
        evaluation=L.evaluate("reuse", "{pair}", "{rep}"),
    log:
        L.log_of(L.evaluate("reuse", "{pair}", "{rep}")),
    params:
        task=lambda w: E.task_json[E.pair[w.pair].target],
        expect_seed=lambda w: E.expect_seed_args("reuse", w.pair, w.rep),

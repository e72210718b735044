# REUSE (docs/method.md section 1): EXPLORE on the target with reuse babbling from the source's
# bins of the same repetition. Pairs whose target runs on hardware take recorded runs instead.


rule reuse_babbling:
    input:
        bins=lambda w: L.transfer(E.pair[w.pair].source, w.rep),
    output:
        run=L.reuse("{pair}", "{rep}"),
    log:
        L.log_of(L.reuse("{pair}", "{rep}")),
    priority: 1
    conda:
        "../envs/reuse.yaml"
    params:
        **E.exploration_params(),
        task=lambda w: E.task_json[E.pair[w.pair].target],
        seed=lambda w: E.reuse_seed(w.rep),
        p_transfer=config["reuse"]["p_transfer"],
        learner=E.learner,
        abandon=E.abandon,
        stage_hash=E.stage_hash["reuse"],
    shell:
        "python -m reuse reuse --task {params.task:q} --bins {input.bins:q} --seed {params.seed:q}"
        " --n {params.n:q} --k-boot {params.k_boot:q} --p-goal {params.p_goal:q}"
        " --p-random {params.p_random:q} --p-transfer {params.p_transfer:q}"
        " --grid-cells {params.grid_cells:q} --saliency-cells {params.saliency_cells:q}"
        " {params.learner:q} {params.abandon:q} --out {output.run:q} > {log:q} 2>&1"

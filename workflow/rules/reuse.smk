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
        # the bins' seed is their source run's; the experiments' copy (no `pair`) reads simulated runs
        expect_source_seed=lambda w: E.expect_seed_args(
            "explore",
            E.pair[w.pair].source if w.get("pair") in E.pair else None,
            w.rep,
            "--expect-source-seed",
        ),
    shell:
        "python -m reuse reuse --task {params.task:q} --bins {input.bins:q} --seed {params.seed:q}"
        " --n {params.n:q} --k-boot {params.k_boot:q} --p-goal {params.p_goal:q}"
        " --p-random {params.p_random:q} --p-transfer {params.p_transfer:q}"
        " --grid-cells {params.grid_cells:q} --saliency-cells {params.saliency_cells:q}"
        " {params.learner:q} {params.abandon:q} {params.expect_source_seed:q}"
        " --out {output.run:q} > {log:q} 2>&1"

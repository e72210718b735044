# TRANSFER (docs/method.md section 1): the bins of one source exploration (simulated or recorded).


rule transfer_bins:
    input:
        source=lambda w: L.explore_run(w.task, w.rep),
    output:
        bins=L.transfer("{task}", "{rep}"),
    log:
        L.log_of(L.transfer("{task}", "{rep}")),
    priority: 2
    conda:
        "../envs/reuse.yaml"
    params:
        grid_cells=config["grid"]["cells"],
        saliency_cells=config["grid"]["saliency_cells"],
        stage_hash=E.stage_hash["transfer"],
        # the sweep's and the experiments' copies (no `task` wildcard) read simulated runs
        expect_seed=lambda w: E.expect_seed_args("explore", w.get("task"), w.rep),
    shell:
        "python -m reuse transfer --source {input.source:q} --grid-cells {params.grid_cells:q}"
        " --saliency-cells {params.saliency_cells:q} --out {output.bins:q}"
        " {params.expect_seed:q} > {log:q} 2>&1"

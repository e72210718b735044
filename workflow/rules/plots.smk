# Figures (docs/method.md section 6): PNG + SVG + a *.provenance.json sidecar each, marked for the report.


rule fig4_command:
    input:
        run=lambda w: reuse_run(*fig_ref("fig4")),
    output:
        command="data/plots/fig4/command.json",
    log:
        "data/logs/plots/fig4_command.log",
    conda:
        "../envs/reuse.yaml"
    params:
        code=CODE["plots"],
    script:
        "../scripts/fig4_command.py"


rule fig4_episode:
    input:
        command="data/plots/fig4/command.json",
    output:
        trajectory="data/plots/fig4/trajectory.parquet",
        effect="data/plots/fig4/effect.json",
    log:
        "data/logs/plots/fig4_episode.log",
    conda:
        "../envs/reuse.yaml"
    params:
        task=TASK_JSON[PLOTS["fig4"]["target"]],
        code=CODE["episode"],
    shell:
        "python -m reuse episode --task {params.task:q} --command {input.command}"
        " --record {output.trajectory} > {output.effect} 2> {log}"


rule fig4:
    input:
        trajectory="data/plots/fig4/trajectory.parquet",
        command="data/plots/fig4/command.json",
        effect="data/plots/fig4/effect.json",
    output:
        png=report(
            "data/plots/fig4_reused_command.png",
            caption="../report/fig4.rst",
            category="Figures",
            subcategory="Fig. 4 reused command",
        ),
        svg="data/plots/fig4_reused_command.svg",
        provenance="data/plots/fig4_reused_command.provenance.json",
    log:
        "data/logs/plots/fig4.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **figure_params([fig_ref("fig4")[0]], fig="fig4", repetition=fig_ref("fig4")[1]),
        source=PLOTS["fig4"]["source"],
        target=PLOTS["fig4"]["target"],
        repetition=fig_ref("fig4")[1],
    script:
        "../scripts/fig4.py"


rule fig5:
    input:
        **curve_inputs(PAIRS),
    output:
        png=report(
            "data/plots/fig5_error.png",
            caption="../report/fig5.rst",
            category="Figures",
            subcategory="Fig. 5 error with and without reuse",
        ),
        svg="data/plots/fig5_error.svg",
        provenance="data/plots/fig5_error.provenance.json",
    log:
        "data/logs/plots/fig5.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **figure_params(PAIRS, fig="fig5"),
        pairs=[pair_arrow(p) for p in PAIRS],
        reuse_labels=curve_labels(PAIRS)["reuse"],
        explore_labels=curve_labels(PAIRS)["explore"],
    script:
        "../scripts/curves.py"


rule fig6:
    input:
        **curve_inputs([pair_label(PLOTS["fig6"])]),
    output:
        png=report(
            "data/plots/fig6_robustness.png",
            caption="../report/fig6.rst",
            category="Figures",
            subcategory="Fig. 6 dissimilar task",
        ),
        svg="data/plots/fig6_robustness.svg",
        provenance="data/plots/fig6_robustness.provenance.json",
    log:
        "data/logs/plots/fig6.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **figure_params([pair_label(PLOTS["fig6"])], fig="fig6"),
        pairs=[pair_arrow(pair_label(PLOTS["fig6"]))],
        reuse_labels=curve_labels([pair_label(PLOTS["fig6"])])["reuse"],
        explore_labels=curve_labels([pair_label(PLOTS["fig6"])])["explore"],
    script:
        "../scripts/curves.py"


rule coverage:
    input:
        **curve_inputs(PAIRS),
    output:
        png=report(
            "data/plots/coverage.png",
            caption="../report/coverage.rst",
            category="Figures",
            subcategory="Coverage",
        ),
        svg="data/plots/coverage.svg",
        provenance="data/plots/coverage.provenance.json",
    log:
        "data/logs/plots/coverage.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **figure_params(PAIRS, fig="coverage"),
        pairs=[pair_arrow(p) for p in PAIRS],
        reuse_labels=curve_labels(PAIRS)["reuse"],
        explore_labels=curve_labels(PAIRS)["explore"],
    script:
        "../scripts/curves.py"


rule fig7:
    input:
        **fig7_runs(),
    output:
        png=report(
            "data/plots/fig7_end_positions.png",
            caption="../report/fig7.rst",
            category="Figures",
            subcategory="Fig. 7 end positions",
        ),
        svg="data/plots/fig7_end_positions.svg",
        provenance="data/plots/fig7_end_positions.provenance.json",
    log:
        "data/logs/plots/fig7.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **figure_params([fig_ref("fig7")[0]], fig="fig7", repetition=fig_ref("fig7")[1]),
        source=PLOTS["fig7"]["source"],
        target=PLOTS["fig7"]["target"],
        repetition=fig_ref("fig7")[1],
    script:
        "../scripts/fig7.py"


rule claims:
    input:
        **curve_inputs(PAIRS),
        runs_explore=count_runs()["explore"],
        runs_reuse=count_runs()["reuse"],
    output:
        markdown=report(
            "data/plots/claims.md",
            caption="../report/claims.rst",
            category="Claims",
        ),
        json="data/plots/claims.json",
        provenance="data/plots/claims.provenance.json",
    log:
        "data/logs/plots/claims.log",
    conda:
        "../envs/reuse.yaml"
    params:
        **figure_params(PAIRS, fig="claims", styled=False),
        pairs=[pair_arrow(p) for p in PAIRS],
        reuse_labels=curve_labels(PAIRS)["reuse"],
        explore_labels=curve_labels(PAIRS)["explore"],
        explore_count_labels=count_labels()["explore"],
        reuse_count_labels=count_labels()["reuse"],
        similar=[pair_arrow(p) for p in similar_pairs()],
        dissimilar=[pair_arrow(p) for p in dissimilar_pairs()],
        window=PLOTS["early_window"],
        n=N,
    script:
        "../scripts/claims.py"

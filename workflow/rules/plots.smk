# Figures (docs/method.md section 6): PNG + SVG + a *.provenance.json sidecar each, marked for
# the report.


rule fig4_command:
    input:
        run=lambda w: L.reuse_run(*E.fig_ref("fig4")),
    output:
        command=L.fig4_file("command.json"),
    log:
        L.log("plots", "fig4_command"),
    priority: 3
    conda:
        "../envs/reuse.yaml"
    params:
        stage_hash=E.stage_hash["plots"],
    script:
        "../scripts/fig4_command.py"


rule fig4_episode:
    input:
        command=L.fig4_file("command.json"),
    output:
        trajectory=L.fig4_file("trajectory.parquet"),
        effect=L.fig4_file("effect.json"),
    log:
        L.log("plots", "fig4_episode"),
    priority: 3
    conda:
        "../envs/reuse.yaml"
    params:
        task=E.task_json[E.fig_pair("fig4").target],
        stage_hash=E.stage_hash["episode"],
    shell:
        "python -m reuse episode --task {params.task:q} --command {input.command:q}"
        " --record {output.trajectory:q} > {output.effect:q} 2> {log:q}"


rule fig4:
    input:
        trajectory=L.fig4_file("trajectory.parquet"),
        command=L.fig4_file("command.json"),
        effect=L.fig4_file("effect.json"),
    output:
        **E.figure_outputs(
            report, "fig4_reused_command", "fig4", "Fig. 4 reused command"
        ),
    log:
        L.log("plots", "fig4"),
    priority: 3
    conda:
        "../envs/reuse.yaml"
    params:
        **E.single_run_figure_params("fig4"),
        input_seeds=E.input_seeds("fig4"),
    script:
        "../scripts/fig4.py"


rule fig5:
    input:
        **E.curve_inputs(E.pairs),
    output:
        **E.figure_outputs(
            report, "fig5_error", "fig5", "Fig. 5 error with and without reuse"
        ),
    log:
        L.log("plots", "fig5"),
    conda:
        "../envs/reuse.yaml"
    params:
        **E.figure_params(E.pairs, fig="fig5"),
        input_seeds=E.input_seeds("fig5", E.pairs),
        pairs=E.arrows(E.pairs),
        reuse_labels=E.curve_labels(E.pairs)["reuse"],
        explore_labels=E.curve_labels(E.pairs)["explore"],
    script:
        "../scripts/curves.py"


use rule fig5 as coverage with:
    output:
        **E.figure_outputs(report, "coverage", "coverage", "Coverage"),
    log:
        L.log("plots", "coverage"),
    params:
        **E.figure_params(E.pairs, fig="coverage"),


use rule fig5 as fig6 with:
    input:
        **E.curve_inputs([E.fig_ref("fig6")[0]]),
    output:
        **E.figure_outputs(report, "fig6_robustness", "fig6", "Fig. 6 dissimilar task"),
    log:
        L.log("plots", "fig6"),
    params:
        **E.figure_params([E.fig_ref("fig6")[0]], fig="fig6"),
        input_seeds=E.input_seeds("fig6", [E.fig_ref("fig6")[0]]),
        pairs=E.arrows([E.fig_ref("fig6")[0]]),
        reuse_labels=E.curve_labels([E.fig_ref("fig6")[0]])["reuse"],
        explore_labels=E.curve_labels([E.fig_ref("fig6")[0]])["explore"],
        dissimilar=E.arrows(E.dissimilar_pairs()),


rule fig7:
    input:
        **E.fig7_runs(),
    output:
        **E.figure_outputs(report, "fig7_end_positions", "fig7", "Fig. 7 end positions"),
    log:
        L.log("plots", "fig7"),
    priority: 3
    conda:
        "../envs/reuse.yaml"
    params:
        **E.single_run_figure_params("fig7"),
        input_seeds=E.input_seeds("fig7"),
    script:
        "../scripts/fig7.py"


rule claims:
    input:
        **E.curve_inputs(E.pairs),
        runs_explore=E.count_runs()["explore"],
        runs_reuse=E.count_runs()["reuse"],
    output:
        markdown=report(
            L.plot("claims", "md"),
            caption="../report/claims.rst",
            category="Claims",
        ),
        json=L.plot("claims", "json"),
        provenance=L.plot("claims", "provenance.json"),
    log:
        L.log("plots", "claims"),
    conda:
        "../envs/reuse.yaml"
    params:
        **E.figure_params(E.pairs, fig="claims", styled=False),
        input_seeds=E.input_seeds("claims", E.pairs),
        pairs=E.arrows(E.pairs),
        reuse_labels=E.curve_labels(E.pairs)["reuse"],
        explore_labels=E.curve_labels(E.pairs)["explore"],
        explore_count_labels=E.count_labels()["explore"],
        reuse_count_labels=E.count_labels()["reuse"],
        similar=E.arrows(E.similar_pairs()),
        dissimilar=E.arrows(E.dissimilar_pairs()),
        window=E.plots["early_window"],
        late_window=E.plots["late_window"],
        end_window=int(E.plots["end_window"]),
        effects_window=int(E.plots["effects_window"]),
        shapes=E.shapes(),
        n=E.n,
        repetitions=E.reps,
    script:
        "../scripts/claims.py"


from reuse.plots.results import REASONS  # noqa: E402


rule results:
    input:
        claims=L.plot("claims", "json"),
    output:
        markdown=L.plot("results", "md"),
    log:
        L.log("plots", "results"),
    conda:
        "../envs/reuse.yaml"
    params:
        stage_hash=E.stage_hash["plots"],
        # the text, not the path: a copy of the workflow elsewhere renders the same fragment
        reasons=(REPO / REASONS).read_text(),
    script:
        "../scripts/results.py"


# `snakemake --report`: the report shows this config's run or nothing (reuse.workflow.report);
# the banner is read by workflow/report/workflow.rst.
from reuse.workflow import report as wfreport  # noqa: E402

if wfreport.building_report(sys.argv):
    config["report_banner"] = wfreport.check_or_exit(
        _CFG,
        [rules.fig4, rules.fig5, rules.coverage, rules.fig6, rules.fig7, rules.claims],
        _FILES + list(workflow.overwrite_configfiles),
        dict(workflow.config_settings.config),
    )

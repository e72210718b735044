# `snakemake -j2 abandon`: plain reuse, abandoning reuse (reuse.abandon on) and no reuse on the
# similar and dissimilar pairs of the `abandon` block (paper sections VI-B.1 and VII).


rule abandon_results:
    input:
        **X.abandon_inputs(),
    output:
        png=report(
            X.outputs("abandon")["figure"]["png"],
            caption="../report/abandon.rst",
            category="Experiments",
            subcategory="Abandoning reuse",
        ),
        svg=X.outputs("abandon")["figure"]["svg"],
        provenance=X.outputs("abandon")["figure"]["provenance.json"],
        markdown=report(
            X.outputs("abandon")["table"]["md"],
            caption="../report/abandon_claims.rst",
            category="Experiments",
            subcategory="Abandoning reuse",
        ),
        json=X.outputs("abandon")["table"]["json"],
        table_provenance=X.outputs("abandon")["table"]["provenance.json"],
        fragment=X.outputs("abandon")["fragment"],
    log:
        L.log("plots", "abandon"),
    conda:
        "../envs/reuse.yaml"
    params:
        **X.figure_params("abandon"),
        similar=[p.arrow for p in X.similar],
        dissimilar=[p.arrow for p in X.dissimilar],
        reuse_labels=X.abandon_labels()["reuse"],
        explore_labels=X.abandon_labels()["explore"],
        target_tasks={p.arrow: X.task_json(p.target) for p in X.pairs["abandon"]},
        window=E.plots["early_window"],
        repetitions=X.reps["abandon"],
        alpha=config["abandon"]["alpha"],
        n=E.n,
    script:
        "../scripts/abandon.py"


rule abandon:
    input:
        X.targets("abandon"),

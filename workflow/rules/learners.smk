# `snakemake -j2 learners`: the pairs of the `learners` block under each learner kind (paper
# section VII), one figure of e(t) with and without reuse and one claims table.


rule learners_results:
    input:
        **X.learner_inputs(),
    output:
        png=report(
            X.outputs("learners")["figure"]["png"],
            caption="../report/learners.rst",
            category="Experiments",
            subcategory="Learner comparison",
        ),
        svg=X.outputs("learners")["figure"]["svg"],
        provenance=X.outputs("learners")["figure"]["provenance.json"],
        markdown=report(
            X.outputs("learners")["table"]["md"],
            caption="../report/learners_claims.rst",
            category="Experiments",
            subcategory="Learner comparison",
        ),
        json=X.outputs("learners")["table"]["json"],
        table_provenance=X.outputs("learners")["table"]["provenance.json"],
        fragment=X.outputs("learners")["fragment"],
    log:
        L.log("plots", "learners"),
    conda:
        "../envs/reuse.yaml"
    params:
        **X.figure_params("learners"),
        learners=X.kinds,
        pairs=[p.arrow for p in X.pairs["learners"]],
        reuse_labels=X.learner_labels()["reuse"],
        explore_labels=X.learner_labels()["explore"],
        window=E.plots["early_window"],
        repetitions=X.reps["learners"],
        alpha=config["learners"]["alpha"],
        n=E.n,
    script:
        "../scripts/learners.py"


rule learners:
    input:
        X.targets("learners"),

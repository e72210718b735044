# `snakemake -j2 learners`: the pairs of the `learners` block under each learner kind (paper
# section VII), one figure of e(t) with and without reuse and one claims table (the rule
# `learners_results` of experiments.smk).


rule learners:
    input:
        X.targets("learners"),

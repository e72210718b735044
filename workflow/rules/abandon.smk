# `snakemake -j2 abandon`: plain reuse, abandoning reuse (reuse.abandon on) and no reuse on the
# similar and dissimilar pairs of the `abandon` block (paper sections VI-B.1 and VII); the figure
# and claims table come from the rule `abandon_results` of experiments.smk.


rule abandon:
    input:
        X.targets("abandon"),

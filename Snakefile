# The paper's simulation experiments (docs/method.md section 6): EXPLORE -> TRANSFER bins ->
# REUSE -> nearest-neighbour evaluation -> figures. `snakemake -j2 all`; see docs/workflow.md.
# The config files (config/config.yaml, then each --configfile) are read by common.smk.

from snakemake.utils import min_version

min_version("9.0")


include: "workflow/rules/common.smk"
include: "workflow/rules/explore.smk"
include: "workflow/rules/transfer.smk"
include: "workflow/rules/reuse.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/plots.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/experiments.smk"
include: "workflow/rules/learners.smk"
include: "workflow/rules/abandon.smk"
include: "workflow/rules/publish.smk"


report: "workflow/report/workflow.rst"


localrules:
    all,
    sweep,
    learners,
    abandon,


rule all:
    default_target: True
    input:
        L.figures(),
        E.lineage(),
        SWEEP.targets() if SWEEP.enabled else [],


rule sweep:
    input:
        SWEEP.targets(),

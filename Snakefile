# The paper's simulation experiments (docs/method.md section 6): EXPLORE -> TRANSFER bins -> REUSE ->
# nearest-neighbour evaluation -> figures. `snakemake -j2 all`; see docs/workflow.md.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/explore.smk"
include: "workflow/rules/transfer.smk"
include: "workflow/rules/reuse.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/plots.smk"
include: "workflow/rules/sweep.smk"


report: "workflow/report/workflow.rst"


localrules:
    all,
    sweep,


rule all:
    default_target: True
    input:
        FIGURES,
        SWEEP_TARGETS if SWEEP["enabled"] else [],


rule sweep:
    input:
        SWEEP_TARGETS,

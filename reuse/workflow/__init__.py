"""The Snakemake workflow's plain Python: config loading and validation (`config`), the file
layout (`layout`), per-stage source hashes (`codeversion`), rule params (`params`) and the
parameter sweep (`sweep`).
`workflow/rules/common.smk` only wires these into Snakemake."""

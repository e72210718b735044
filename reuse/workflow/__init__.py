"""The Snakemake workflow's plain Python: config loading and validation (`config`), the file
layout (`layout`), per-stage source hashes (`codeversion`), rule params (`params`), the
parameter sweep (`sweep`) and the end of a run (`timers`).
`workflow/rules/common.smk` and `hooks.smk` only wire these into Snakemake."""

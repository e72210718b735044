"""Adapter: the run's Workflow Run RO-Crate (reuse.publish)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.publish import build_crate  # noqa: E402

sm = snakemake  # noqa: F821
build_crate(sm.output.crate, outputs=sm.input.outputs, lineage=sm.input.lineage, config_files=sm.input.configs,
            overrides=sm.params.overrides, with_data=sm.params.with_data, repo=sm.params.repo,
            output_dir=sm.params.output_dir)

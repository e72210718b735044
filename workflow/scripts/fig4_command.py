"""Adapter: pick Fig. 4's reused command from a REUSE run (reuse.plots.workflow)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots.workflow import select_reused_command, write_json  # noqa: E402

write_json(select_reused_command(snakemake.input.run), snakemake.output.command)  # noqa: F821

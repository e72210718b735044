"""Adapter: the sweep's summary figure and table (reuse.plots)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import Style, sweep_advantage, sweep_summary  # noqa: E402
from reuse.plots.workflow import save_with_provenance, write_text  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
window = tuple(sm.params.window)
advantage = sweep_advantage(sm.input.reuse, sm.params.reuse_labels, sm.input.explore, sm.params.explore_labels,
                            window)
write_text(advantage.to_csv(index=False, float_format="%.6g"), sm.output.table)
fig = sweep_summary(advantage, style=Style.from_dict(params), window=window)
save_with_provenance(fig, sm.output.png, sm.output.svg, sm.output.provenance, sm.input, params)

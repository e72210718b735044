"""Adapter: Fig. 7, object end positions by strategy with salient / total counts (reuse.plots)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import Style, effects_frame, end_positions  # noqa: E402
from reuse.plots.workflow import save_with_provenance  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
source, target = sm.params.source, sm.params.target
panels = [
    (source, effects_frame(sm.input.source), False),
    (target, effects_frame(sm.input.target), False),
    (sm.params.title, effects_frame(sm.input.reuse), True),
]
fig = end_positions(panels, Style.from_dict(params))
save_with_provenance(fig, sm.output.png, sm.output.svg, sm.output.provenance, sm.input, params)

"""Adapter: Fig. 5, Fig. 6 and the coverage curves from evaluation files (reuse.plots)."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import Style, coverage_curves, error_curves, robustness  # noqa: E402
from reuse.plots.workflow import curves_from_inputs, save_with_provenance  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
curves = curves_from_inputs(sm.input.reuse, sm.params.reuse_labels, sm.input.explore, sm.params.explore_labels)
style = Style.from_dict(params)
draw = {"fig5": error_curves, "coverage": coverage_curves}
if sm.params.fig == "fig6":
    fig = robustness(curves, sm.params.pairs[0], style, dissimilar=sm.params.pairs[0] in sm.params.dissimilar)
else:
    fig = draw[sm.params.fig](curves, sm.params.pairs, style)
save_with_provenance(fig, sm.output.png, sm.output.svg, sm.output.provenance, sm.input, params)

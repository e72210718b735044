"""Adapter: the paper's seven claims as measured (reuse.plots.claims), as Markdown and JSON."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import claims_markdown, effects_frame, measure_claims  # noqa: E402
from reuse.plots.workflow import curves_from_inputs, write_json, write_provenance, write_text  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
curves = curves_from_inputs(sm.input.reuse, sm.params.reuse_labels, sm.input.explore, sm.params.explore_labels)
explore_labels, reuse_labels = sm.params.explore_count_labels, sm.params.reuse_count_labels
runs = {
    "explore": {(t, int(r)): effects_frame(p) for p, (t, r) in zip(sm.input.runs_explore, explore_labels)},
    "reuse": {(pair, int(r)): effects_frame(p) for p, (pair, r) in zip(sm.input.runs_reuse, reuse_labels)},
}
setup = {key: params[key] for key in ("n", "repetitions", "pairs", "similar", "dissimilar", "end_window",
                                      "effects_window")}
setup.update(early_window=tuple(params["window"]), late_window=tuple(params["late_window"]),
             shapes=dict(params["shapes"]))
claims = measure_claims(curves, runs, setup)
write_json(claims, sm.output.json)
write_text(claims_markdown(claims), sm.output.markdown)
write_provenance([sm.output.markdown, sm.output.json], sm.output.provenance, sm.input, params)

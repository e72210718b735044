"""Adapter: the paper's claims as measured (reuse.plots.claims), as Markdown and JSON."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

import pandas as pd  # noqa: E402

from reuse.plots import claims_markdown, effects_frame, measure_claims  # noqa: E402
from reuse.plots.data import pair_title  # noqa: E402
from reuse.plots.workflow import curves_from_inputs, write_json, write_provenance, write_text  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
curves = curves_from_inputs(sm.input.reuse, sm.params.reuse_labels, sm.input.explore, sm.params.explore_labels)


def pooled(paths, labels, fmt):
    groups = {}
    for path, label in zip(paths, labels):
        groups.setdefault(fmt(label), []).append(effects_frame(path))
    return {name: pd.concat(frames, ignore_index=True) for name, frames in groups.items()}


counts = pooled(sm.input.runs_explore, sm.params.explore_count_labels, lambda t: f"EXPLORE {t}")
counts.update(pooled(sm.input.runs_reuse, sm.params.reuse_count_labels, lambda p: f"REUSE {pair_title(p)}"))
claims = measure_claims(curves, sm.params.pairs, tuple(sm.params.window), sm.params.similar, sm.params.dissimilar,
                        counts, sm.params.n)
write_json(claims, sm.output.json)
write_text(claims_markdown(claims), sm.output.markdown)
write_provenance([sm.output.markdown, sm.output.json], sm.output.provenance, sm.input, params)

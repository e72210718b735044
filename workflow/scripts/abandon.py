"""Adapter: abandoning reuse (reuse.plots.experiments): figure and claims table."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import Style  # noqa: E402
from reuse.plots.experiments import (ABANDONING, NO_REUSE, REUSE, abandon_claims, abandon_curves,  # noqa: E402
                                     abandon_markdown, curves, reach_overlap, reuse_record)
from reuse.plots.experiments_results import abandon_fragment  # noqa: E402
from reuse.plots.workflow import save_with_provenance, write_json, write_provenance, write_text  # noqa: E402
from reuse.sim.task import Task  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
labels = sm.params.reuse_labels
frame = curves([(REUSE, {}, sm.input.reuse, labels), (ABANDONING, {}, sm.input.abandoning, labels),
                (NO_REUSE, {}, sm.input.explore, sm.params.explore_labels)])
pairs = list(sm.params.similar) + list(sm.params.dissimilar)
records = {p: {REUSE: [], ABANDONING: []} for p in pairs}
overlap = {p: {"salient": 0, "reaching": 0} for p in pairs}
targets = {p: Task.from_dict(json.loads(sm.params.target_tasks[p]), source=f"target task of {p}") for p in pairs}
by_source = {}  # source run -> the pairs whose overlap it measures
for i, (source, target, _rep) in enumerate(labels):
    pair = f"{source}->{target}"
    records[pair][REUSE].append(reuse_record(sm.input.runs_reuse[i]))
    records[pair][ABANDONING].append(reuse_record(sm.input.runs_abandoning[i]))
    by_source.setdefault(sm.input.sources[i], []).append(pair)
for run, run_pairs in by_source.items():
    for pair, counts in reach_overlap(run, {p: targets[p] for p in run_pairs}).items():
        for key, value in counts.items():
            overlap[pair][key] += value
fig = abandon_curves(frame, pairs, records, Style.from_dict(params))
save_with_provenance(fig, sm.output.png, sm.output.svg, sm.output.provenance, sm.input, params)
claims = abandon_claims(frame, sm.params.similar, sm.params.dissimilar, tuple(sm.params.window), records, overlap,
                        sm.params.n, sm.params.alpha)
write_json(claims, sm.output.json)
write_text(abandon_markdown(claims), sm.output.markdown)
write_text(abandon_fragment(claims, sm.params.repetitions), sm.output.fragment)
write_provenance([sm.output.markdown, sm.output.json, sm.output.fragment], sm.output.table_provenance, sm.input, params)

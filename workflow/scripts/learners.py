"""Adapter: the learner comparison (reuse.plots.experiments): figure and claims table."""

import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import Style  # noqa: E402
from reuse.plots.experiments import NO_REUSE, REUSE, curves, learner_claims, learner_curves, learner_markdown  # noqa: E402
from reuse.plots.experiments_results import learners_fragment  # noqa: E402
from reuse.plots.workflow import save_with_provenance, write_json, write_provenance, write_text  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
groups = []
for kind in sm.params.learners:
    reuse = [(p, lab[1:]) for p, lab in zip(sm.input.reuse, sm.params.reuse_labels) if lab[0] == kind]
    explore = [(p, lab[1:]) for p, lab in zip(sm.input.explore, sm.params.explore_labels) if lab[0] == kind]
    groups += [(REUSE, {"learner": kind}, [p for p, _ in reuse], [lab for _, lab in reuse]),
               (NO_REUSE, {"learner": kind}, [p for p, _ in explore], [lab for _, lab in explore])]
frame = curves(groups)
fig = learner_curves(frame, sm.params.pairs, sm.params.learners, Style.from_dict(params))
save_with_provenance(fig, sm.output.png, sm.output.svg, sm.output.provenance, sm.input, params)
claims = learner_claims(frame, sm.params.pairs, sm.params.learners, tuple(sm.params.window), sm.params.alpha)
write_json(claims, sm.output.json)
write_text(learner_markdown(claims), sm.output.markdown)
write_text(learners_fragment(claims, sm.params.repetitions, sm.params.n), sm.output.fragment)
write_provenance([sm.output.markdown, sm.output.json, sm.output.fragment], sm.output.table_provenance, sm.input, params)

"""Adapter: this config's section of docs/results.md, from its claims (reuse.plots.results)."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots.results import parse_reasons, results_fragment  # noqa: E402
from reuse.plots.workflow import write_text  # noqa: E402

sm = snakemake  # noqa: F821
claims = json.loads(open(sm.input.claims).read())
write_text(results_fragment(claims, parse_reasons(sm.params.reasons)), sm.output.markdown)

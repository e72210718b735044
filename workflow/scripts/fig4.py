"""Adapter: Fig. 4, the reused command replayed in the target scene (reuse.plots)."""

import json
import sys

sys.stderr = open(snakemake.log[0], "w")  # noqa: F821 - snakemake is injected

from reuse.plots import Style, reused_command  # noqa: E402
from reuse.plots.workflow import save_with_provenance  # noqa: E402
from reuse.store.trajectory import read_trajectory  # noqa: E402

sm = snakemake  # noqa: F821
params = dict(sm.params.items())
traj, meta = read_trajectory(sm.input.trajectory)
command = json.loads(open(sm.input.command).read())
effect = json.loads(open(sm.input.effect).read())
title = (f"{sm.params.title}, repetition {sm.params.repetition}: command of source "
         f"row {command['source_row']} (step {command['t']})\n"
         f"effect dx = {effect['dx']:.1f} mm, dy = {effect['dy']:.1f} mm, saliency {effect['saliency']:g}")
fig = reused_command(traj, meta, title, Style.from_dict(params))
save_with_provenance(fig, sm.output.png, sm.output.svg, sm.output.provenance, sm.input, params)

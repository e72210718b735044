"""Adapter: the one script of the `<experiment>_results` rules. They are made in a loop, and a
rule's script path is bound when the job runs (the loop's last value), so this runs
workflow/scripts/<fig>.py for the rule's own `fig` param (learners or abandon)."""

import runpy
from pathlib import Path

import reuse

SCRIPTS = Path(reuse.__file__).resolve().parent.parent / "workflow" / "scripts"
runpy.run_path(str(SCRIPTS / f"{snakemake.params.fig}.py"), init_globals={"snakemake": snakemake})  # noqa: F821

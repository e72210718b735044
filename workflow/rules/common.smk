# Wiring only: the config, paths, stage hashes and params come from the reuse.workflow package
# (importable and unit-tested); this file loads them into Snakemake's globals.

import os
import sys
from pathlib import Path

REPO = Path(workflow.basedir).resolve()
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
from reuse.errors import ReuseError  # noqa: E402  (needs REPO on sys.path)
from reuse.workflow import config as wfconfig  # noqa: E402
from reuse.workflow.params import Experiment  # noqa: E402
from reuse.workflow.sweep import Sweep  # noqa: E402

# Jobs (local, or on a cluster node, which inherits this environment) find the package and
# the interpreter Snakemake runs under, whatever the caller's PATH.
os.environ.update(
    {
        "PYTHONPATH": os.pathsep.join(
            [str(REPO)]
            + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
        ),
        # One BLAS thread per job: -j sets the parallelism, and a fixed thread count keeps
        # floating-point sums, so results, identical from one machine to the next.
        **{
            var: os.environ.get(var, "1")
            for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
        },
        "PATH": os.pathsep.join(
            [str(Path(sys.executable).parent), os.environ.get("PATH", "")]
        ),
    }
)

# The config files are read here, strictly (a duplicate key or a NaN is one line naming the file
# and line), in Snakemake's order: config/config.yaml, each --configfile, then --config.
_FILES = [wfconfig.MAIN_CONFIG] if os.path.exists(wfconfig.MAIN_CONFIG) else []
# listed as the `configfile:` directive would (for the report)
workflow.configfiles.extend(_FILES)
try:
    if not (_FILES or workflow.overwrite_configfiles):
        raise ReuseError(f"{wfconfig.MAIN_CONFIG}: config file not found")
    _CFG, _ = wfconfig.load(
        _FILES + list(workflow.overwrite_configfiles),
        dict(workflow.config_settings.config),
    )
    E = Experiment(_CFG, REPO)
    SWEEP = Sweep(E)
except ReuseError as exc:
    raise SystemExit(f"config error: {exc}") from None
config.clear()
config.update(_CFG)
L = E.layout


def _alternation(names):
    return "|".join(sorted(names)) if names else "(?!x)x"


wildcard_constraints:
    rep=r"\d+",
    task=_alternation(E.tasks),
    simtask=_alternation(E.sim_tasks),
    pair=_alternation(E.pairs),
    fig=r"[a-z0-9_]+",

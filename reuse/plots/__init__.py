"""Figures of the paper's experiments, as importable functions over tidy pandas frames.

The workflow's adapters (workflow/scripts/) only turn the snakemake object into calls of these.
The names load on first use: the Snakefile reads constants of `reuse.plots.results` at every
parse, and the plotting stack (matplotlib, pandas, scipy.stats) takes seconds to import.
"""

import importlib
import sys

from ..errors import ReuseError

_HOME = {
    "claims": ("claims_markdown", "measure_claims"),
    "data": ("curves_for_pair", "early_error", "effects_frame", "energy_distance", "evaluation_frame",
             "pair_name", "pair_title", "strategy_counts", "sweep_advantage", "window_error"),
    "figures": ("coverage_curves", "end_positions", "error_curves", "reused_command", "robustness",
                "sweep_summary"),
    "style": ("Style", "save_figure"),
}
_MODULE_OF = {name: module for module, names in _HOME.items() for name in names}
__all__ = sorted(_MODULE_OF)


def __getattr__(name):
    if name not in _MODULE_OF:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_MODULE_OF[name]}"), name)


def __dir__():
    return sorted(set(globals()) | set(__all__))


def _one_line_errors(kind, value, tb):
    """A workflow script ends on a ReuseError (disk full, a bad input) with its one line, as the
    command line does, instead of a traceback."""
    if issubclass(kind, ReuseError):
        print(f"error: {value}", file=sys.stderr, flush=True)
    else:
        sys.__excepthook__(kind, value, tb)


if "snakemake" in vars(sys.modules.get("__main__", sys)) and sys.excepthook is sys.__excepthook__:
    sys.excepthook = _one_line_errors  # only in a Snakemake script's process, which injects `snakemake`

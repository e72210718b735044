"""Figures of the paper's experiments, as importable functions over tidy pandas frames.

The workflow's adapters (workflow/scripts/) only turn the snakemake object into calls of these.
"""

from .claims import claims_markdown, measure_claims
from .data import (curves_for_pair, early_error, effects_frame, energy_distance, evaluation_frame, pair_name,
                   pair_title, strategy_counts, sweep_advantage, window_error)
from .figures import coverage_curves, end_positions, error_curves, reused_command, robustness, sweep_summary
from .style import Style, save_figure

__all__ = [
    "Style", "save_figure", "evaluation_frame", "effects_frame", "curves_for_pair", "early_error",
    "strategy_counts", "sweep_advantage", "window_error", "energy_distance", "pair_name", "pair_title",
    "error_curves", "coverage_curves", "robustness",
    "end_positions", "reused_command", "sweep_summary", "measure_claims", "claims_markdown",
]

"""The parameter sweep: one Paramspace over p_transfer x k_boot x grid for REUSE. EXPLORE (and so
TRANSFER) depends on k_boot and grid only, so it gets the projected space, shared by every
p_transfer."""

from __future__ import annotations

import pandas as pd
from snakemake.utils import Paramspace

from ..pairs import Pair
from .params import Experiment, canonical_hash

SWEPT = ("p_transfer", "k_boot", "grid")
# a stage rule's param -> the Paramspace wildcard that holds it and its type
POINT_PARAM = {"p_transfer": ("p_transfer", float), "k_boot": ("k_boot", int), "grid_cells": ("grid", int)}


def _from_path(wildcard, cast):
    return lambda w: cast(getattr(w, wildcard))


class Sweep:
    def __init__(self, exp: Experiment):
        self.exp = exp
        self.config = exp.config["sweep"]
        rows = [
            {"p_transfer": float(p), "k_boot": int(k), "grid": int(g)}
            for p in self.config["p_transfer"]
            for k in self.config["k_boot"]
            for g in self.config["grid"]
        ]
        frame = pd.DataFrame(rows, columns=list(SWEPT))
        self.space = Paramspace(frame)
        self.explore_space = Paramspace(frame[["k_boot", "grid"]].drop_duplicates().reset_index(drop=True))
        self.reps = int(self.config["repetitions"])
        self.pair = {Pair.of(p).label: Pair.of(p) for p in self.config["pairs"]}
        self.pairs = list(self.pair)

    @property
    def enabled(self) -> bool:
        return bool(self.config["enabled"])

    def targets_of_pairs(self) -> list[str]:
        return sorted({p.target for p in self.pair.values()})

    # -- paths (point: the Paramspace wildcard pattern, or one instance) ----------------------
    def explore(self, task="{simtask}", point=None, rep="{rep}") -> str:
        return self.exp.layout.sweep("explore", task, point or self.explore_space.wildcard_pattern, rep)

    def transfer(self, task="{simtask}", point=None, rep="{rep}") -> str:
        return self.exp.layout.sweep("transfer", task, point or self.explore_space.wildcard_pattern, rep)

    def reuse(self, pair="{pair}", point=None, rep="{rep}") -> str:
        return self.exp.layout.sweep("reuse", pair, point or self.space.wildcard_pattern, rep)

    def evaluate_explore(self, task="{simtask}", point=None, rep="{rep}") -> str:
        return self.exp.layout.sweep_evaluate("explore", task, point or self.explore_space.wildcard_pattern, rep)

    def evaluate_reuse(self, pair="{pair}", point=None, rep="{rep}") -> str:
        return self.exp.layout.sweep_evaluate("reuse", pair, point or self.space.wildcard_pattern, rep)

    def bins_of(self, w) -> str:
        """The bins a sweep REUSE job reads: the source's at the same k_boot and grid."""
        return self.transfer(self.pair[w.pair].source, f"k_boot~{w.k_boot}/grid~{w.grid}", w.rep)

    def target_task(self, w) -> str:
        """The task JSON of a sweep REUSE job's target."""
        return self.exp.task_json[self.pair[w.pair].target]

    def point_params(self, *names) -> dict:
        """Params (rule names: grid_cells, k_boot, p_transfer) read from the point's path wildcards."""
        return {name: _from_path(*POINT_PARAM[name]) for name in names}

    def targets(self) -> list[str]:
        return self.exp.layout.sweep_targets()

    # -- the summary --------------------------------------------------------------------------
    def eval_inputs(self) -> dict:
        reuse = [
            self.evaluate_reuse(pair, point, r)
            for pair in self.pairs
            for point in self.space.instance_patterns
            for r in range(self.reps)
        ]
        explore = [
            self.evaluate_explore(task, point, r)
            for task in self.targets_of_pairs()
            for point in self.explore_space.instance_patterns
            for r in range(self.reps)
        ]
        return {"reuse": reuse, "explore": explore}

    def reuse_labels(self) -> list:
        return [
            [*self.pair[pair], float(row.p_transfer), int(row.k_boot), int(row.grid), r]
            for pair in self.pairs
            for row in self.space.dataframe.itertuples(index=False)
            for r in range(self.reps)
        ]

    def explore_labels(self) -> list:
        return [
            [task, int(row.k_boot), int(row.grid), r]
            for task in self.targets_of_pairs()
            for row in self.explore_space.dataframe.itertuples(index=False)
            for r in range(self.reps)
        ]

    def config_hash(self) -> str:
        exp = self.exp
        tasks = sorted({t for p in self.pair.values() for t in p})
        return canonical_hash({
            "algorithm": exp.algorithm_params(),
            "sweep": {k: self.config[k] for k in ("repetitions", *SWEPT)},
            "pairs": self.pairs,
            "seeds": exp.config["seeds"],
            "tasks": {t: exp.task_json[t] for t in tasks},
            "style": exp.style_params(),
            "window": exp.plots["early_window"],
        })

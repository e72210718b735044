"""Every path the workflow writes, under one output root (the config's `output_dir`).

Each method takes wildcard patterns or values, so the rules' output patterns and the input
functions' concrete paths come from the same template:

    <root>/explore/<task>/rep<r>.parquet            EXPLORE run (hardware tasks: recorded files)
    <root>/transfer/<task>/rep<r>.parquet           TRANSFER bins of that run
    <root>/reuse/<source>-<target>/rep<r>.parquet   REUSE run on the target with the source's bins
    <root>/evaluate/{explore,reuse}/...             e(t) and coverage of each run
    <root>/plots/                                   figures, sidecars, claims
    <root>/sweep/<stage>/<name>/<point>/rep<r>...   the parameter sweep (Paramspace points)
    <root>/logs/...                                 one log per job, mirroring its output
"""

from __future__ import annotations

import os

FIGURE_NAMES = ("fig4_reused_command", "fig5_error", "fig6_robustness", "fig7_end_positions", "coverage")
FIGURE_EXTS = ("png", "svg", "provenance.json")
CLAIMS_EXTS = ("md", "json", "provenance.json")
SWEEP_SUMMARY_EXTS = ("png", "svg", "provenance.json", "csv")


def _rep(rep) -> str:
    """`rep3` for a value, `rep{rep}` for the wildcard (rep0 and rep00 are one file)."""
    return f"rep{int(rep)}" if str(rep).isdigit() else f"rep{rep}"


class Layout:
    def __init__(self, root: str = "data", explore_files: dict | None = None, reuse_files: dict | None = None):
        self.root = os.path.normpath(root)
        self.explore_files = explore_files or {}  # task -> recorded run files, one per repetition
        self.reuse_files = reuse_files or {}  # pair label -> recorded REUSE run files

    def _path(self, *parts) -> str:
        return "/".join([self.root, *map(str, parts)])

    # -- the stages ---------------------------------------------------------------------------
    def explore(self, task, rep) -> str:
        return self._path("explore", task, f"{_rep(rep)}.parquet")

    def transfer(self, task, rep) -> str:
        return self._path("transfer", task, f"{_rep(rep)}.parquet")

    def reuse(self, pair, rep) -> str:
        return self._path("reuse", pair, f"{_rep(rep)}.parquet")

    def evaluate(self, kind, name, rep) -> str:
        """Evaluation of the EXPLORE run of a task (kind explore) or the REUSE run of a pair."""
        return self._path("evaluate", kind, name, f"{_rep(rep)}.parquet")

    def explore_run(self, task, rep) -> str:
        """The EXPLORE run a later stage reads: produced, or recorded for a hardware task."""
        if task in self.explore_files:
            return self.explore_files[task][int(rep)]
        return self.explore(task, rep)

    def reuse_run(self, pair, rep) -> str:
        if pair in self.reuse_files:
            return self.reuse_files[pair][int(rep)]
        return self.reuse(pair, rep)

    # -- the sweep (point: a Paramspace wildcard pattern or instance pattern) ------------------
    def sweep(self, stage, name, point, rep) -> str:
        return self._path("sweep", stage, name, point, f"{_rep(rep)}.parquet")

    def sweep_evaluate(self, kind, name, point, rep) -> str:
        return self._path("sweep", "evaluate", kind, name, point, f"{_rep(rep)}.parquet")

    def sweep_summary(self, ext) -> str:
        return self._path("sweep", "plots", f"sweep_summary.{ext}")

    # -- figures and logs ---------------------------------------------------------------------
    def plot(self, name, ext) -> str:
        return self._path("plots", f"{name}.{ext}")

    def fig4_file(self, name) -> str:
        """Fig. 4's intermediate files: the command, its trajectory and its effect."""
        return self._path("plots", "fig4", name)

    def log(self, *parts) -> str:
        return self._path("logs", *parts[:-1], f"{parts[-1]}.log")

    def log_of(self, output: str) -> str:
        """The log of the job writing `output`: the same path under <root>/logs, ending .log."""
        rel = output[len(self.root) + 1:] if output.startswith(self.root + "/") else output
        return self._path("logs", os.path.splitext(rel)[0] + ".log")

    def figures(self) -> list[str]:
        """Every figure, its sidecar, the claims table and its results section: the targets of `all`."""
        return [self.plot(name, ext) for name in FIGURE_NAMES for ext in FIGURE_EXTS] + [
            self.plot("claims", ext) for ext in CLAIMS_EXTS
        ] + [self.plot("results", "md")]  # this config's section of docs/results.md

    def sweep_targets(self) -> list[str]:
        return [self.sweep_summary(ext) for ext in SWEEP_SUMMARY_EXTS]

"""What the rules get: the main experiment's tasks, pairs and paths, and every rule param as a
plain Python value (Snakemake compares params by repr), plus the hashes of the figures' configs."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from . import config as wfconfig
from .codeversion import FIGURE_STAGES, stage_hashes
from .layout import Layout
from ..pairs import Pair

STYLE_KEYS = ("style", "context", "palette", "font_scale", "dpi")
FIGURE_KIND = {"fig4": "fig4", "fig7": "fig7"}  # every other figure draws curves


def canonical_hash(value, length: int = 16) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:length]


def _flag_value(value, schema: dict) -> str:
    types = schema.get("type", [])
    types = [types] if isinstance(types, str) else types
    if "integer" in types:
        return str(int(value))
    if "number" in types:
        return repr(float(value))
    return str(value)


# config keys whose CLI flag is not their own name
FLAG_OF = {"kind": "learner"}


def learner_args(learner: dict, schema: dict | None = None) -> list[str]:
    """Every key of the `learner` block as its CLI flag and value (`inverse_maxiter` ->
    `--inverse-maxiter`, `kind` -> `--learner`), in the schema's order; a null value means the
    CLI's default and gives no flag. A list: the shell rules quote each argument."""
    props = (schema or wfconfig.schema())["properties"]["learner"]["properties"]
    order = list(props) + sorted(set(learner) - set(props))
    return [arg for key in order if learner.get(key) is not None
            for arg in (f"--{FLAG_OF.get(key, key).replace('_', '-')}", _flag_value(learner[key], props.get(key, {})))]


def abandon_args(ab: dict) -> list[str]:
    """REUSE's abandon rule (`reuse.abandon`) as CLI arguments; none when off."""
    if not ab["enabled"]:
        return []
    return ["--abandon", "--abandon-window", str(int(ab["window"])),
            "--abandon-min-salient-fraction", repr(float(ab["min_salient_fraction"]))]


def evaluation_args(ev: dict) -> list[str]:
    args = ["--n-goals", str(int(ev["n_goals"])), "--coverage-radius-mm", repr(float(ev["coverage_radius_mm"]))]
    if ev["test_seed"] is not None:
        args += ["--test-seed", str(int(ev["test_seed"]))]
    return args


# The same arguments as one line, for the figures' config hashes and labels.
def learner_flags(learner: dict, schema: dict | None = None) -> str:
    return " ".join(learner_args(learner, schema))


def abandon_flags(ab: dict) -> str:
    return " ".join(abandon_args(ab))


class Experiment:
    """The main experiment of a validated config: tasks, pairs, paths and params."""

    def __init__(self, cfg: dict, repo: Path):
        self.config = cfg
        self.n = int(cfg["interactions"])
        self.reps = int(cfg["repetitions"])
        self.tasks = cfg["tasks"]
        self.task_json = {name: wfconfig.task_json(name, spec) for name, spec in self.tasks.items()}
        self.sim_tasks = sorted(name for name, spec in self.tasks.items() if spec["backend"] == "sim")
        self.pair = {Pair.of(p).label: Pair.of(p) for p in cfg["pairs"]}
        self.pairs = list(self.pair)
        self.plots = cfg["plots"]
        explore_files = {
            name: wfconfig.recorded_runs(spec["runs_dir"], f"tasks.{name}.runs_dir", self.reps)
            for name, spec in self.tasks.items()
            if spec["backend"] == "hardware"
        }
        reuse_files = {
            Pair.of(p).label: wfconfig.recorded_runs(p["runs_dir"], "pairs", self.reps)
            for p in cfg["pairs"]
            if p.get("runs_dir")
        }
        self.layout = Layout(cfg["output_dir"], explore_files, reuse_files)
        self.stage_hash = stage_hashes(repo)
        # the rules' arguments (lists, quoted one by one); the figures' hashes take them joined
        self.learner = learner_args(cfg["learner"])
        self.abandon = abandon_args(cfg["reuse"]["abandon"])
        self.evaluation = evaluation_args(cfg["evaluation"])

    # -- stage params -------------------------------------------------------------------------
    def explore_seed(self, rep) -> int:
        return int(self.config["seeds"]["explore"]) + int(rep)

    def reuse_seed(self, rep) -> int:
        return int(self.config["seeds"]["reuse"]) + int(rep)

    def seed_of(self, kind, name, rep) -> int | None:
        """The seed this config gives the `kind` run ("explore": of task `name`, "reuse": of pair
        `name`); None for a recorded run, whose seed is the recording's."""
        if name in (self.layout.explore_files if kind == "explore" else self.layout.reuse_files):
            return None
        return self.explore_seed(rep) if kind == "explore" else self.reuse_seed(rep)

    def expect_seed_args(self, kind, name, rep, flag="--expect-seed") -> list[str]:
        """`--expect-seed` of a stage reading that run (none for a recorded run)."""
        seed = self.seed_of(kind, name, rep)
        return [] if seed is None else [flag, str(seed)]

    def exploration_params(self) -> dict:
        """The params EXPLORE and REUSE share, as the config writes them."""
        c = self.config
        return dict(n=self.n, k_boot=c["explore"]["k_boot"], p_goal=c["explore"]["p_goal"],
                    p_random=c["explore"]["p_random"], grid_cells=c["grid"]["cells"],
                    saliency_cells=c["grid"]["saliency_cells"])

    def algorithm_params(self) -> dict:
        """The algorithm's values as plain scalars (for figure provenance)."""
        c = self.config
        return {
            "n": self.n,
            "k_boot": int(c["explore"]["k_boot"]),
            "p_goal": float(c["explore"]["p_goal"]),
            "p_random": float(c["explore"]["p_random"]),
            "p_transfer": float(c["reuse"]["p_transfer"]),
            "grid_cells": int(c["grid"]["cells"]),
            "grid_saliency_cells": int(c["grid"]["saliency_cells"]),
            "n_goals": int(c["evaluation"]["n_goals"]),
            "coverage_radius_mm": float(c["evaluation"]["coverage_radius_mm"]),
            "test_seed": c["evaluation"]["test_seed"],
            "learner": " ".join(self.learner),
            "abandon": " ".join(self.abandon),
        }

    def figure_outputs(self, report, name, caption, subcategory) -> dict:
        """One figure's outputs: the PNG (flagged by Snakemake's `report` for the report), SVG, sidecar."""
        return dict(png=report(self.layout.plot(name, "png"), caption=f"../report/{caption}.rst", category="Figures",
                               subcategory=subcategory),
                    svg=self.layout.plot(name, "svg"), provenance=self.layout.plot(name, "provenance.json"))

    def style_params(self) -> dict:
        return {k: self.plots[k] for k in STYLE_KEYS}

    # -- runs behind the figures --------------------------------------------------------------
    def fig_ref(self, fig) -> tuple[str, int]:
        ref = self.plots[fig]
        return Pair.of(ref).label, int(ref.get("repetition", 0))

    def fig_pair(self, fig) -> Pair:
        return self.pair[self.fig_ref(fig)[0]]

    def targets_of(self, pairs) -> list[str]:
        return sorted({self.pair[p].target for p in pairs})

    def tasks_of(self, pairs) -> list[str]:
        return sorted({t for p in pairs for t in self.pair[p]})

    def curve_inputs(self, pairs) -> dict:
        """Evaluations behind error/coverage curves: reuse runs of the pairs and EXPLORE on targets."""
        L = self.layout
        return {
            "reuse": [L.evaluate("reuse", p, r) for p in pairs for r in range(self.reps)],
            "explore": [L.evaluate("explore", t, r) for t in self.targets_of(pairs) for r in range(self.reps)],
        }

    def curve_labels(self, pairs) -> dict:
        """Labels aligned with curve_inputs: [source, target, rep] and [target, rep] lists."""
        return {
            "reuse": [[*self.pair[p], r] for p in pairs for r in range(self.reps)],
            "explore": [[t, r] for t in self.targets_of(pairs) for r in range(self.reps)],
        }

    def input_seeds(self, fig, pairs=()) -> list:
        """[file, seed] pairs of the runs behind a figure (an evaluation records its run's seed),
        which the figure refuses to be drawn from otherwise; recorded runs are left out. A sorted
        list, not a dict: rule params stay plain ordered literals."""
        L = self.layout
        if fig in ("fig4", "fig7"):
            label, rep = self.fig_ref(fig)
            pair = self.pair[label]
            runs = [("reuse", label, rep, L.reuse_run(label, rep))]
            if fig == "fig7":
                runs += [("explore", t, rep, L.explore_run(t, rep)) for t in (pair.source, pair.target)]
        else:
            runs = [("reuse", p, r, L.evaluate("reuse", p, r)) for p in pairs for r in range(self.reps)]
            runs += [("explore", t, r, L.evaluate("explore", t, r)) for t in self.targets_of(pairs)
                     for r in range(self.reps)]
            if fig == "claims":
                runs += [("explore", t, r, L.explore_run(t, r)) for t in self.tasks_of(pairs) for r in range(self.reps)]
                runs += [("reuse", p, r, L.reuse_run(p, r)) for p in pairs for r in range(self.reps)]
        seeds = {path: self.seed_of(kind, name, rep) for kind, name, rep, path in runs}
        return [[path, seed] for path, seed in sorted(seeds.items()) if seed is not None]

    def fig7_runs(self) -> dict:
        """Fig. 7 shows one repetition: EXPLORE on the source, EXPLORE on the target, and REUSE."""
        label, rep = self.fig_ref("fig7")
        pair = self.pair[label]
        L = self.layout
        return {
            "source": L.explore_run(pair.source, rep),
            "target": L.explore_run(pair.target, rep),
            "reuse": L.reuse_run(label, rep),
        }

    def count_runs(self) -> dict:
        """Every run of the main experiment, for the salient / total counts of the claims."""
        L = self.layout
        return {
            "explore": [L.explore_run(t, r) for t in self.tasks_of(self.pairs) for r in range(self.reps)],
            "reuse": [L.reuse_run(p, r) for p in self.pairs for r in range(self.reps)],
        }

    def lineage(self) -> list[str]:
        """Every file the figures of `all` read or trace back to (runs, bins, evaluations, Fig. 4's
        files): targets of `all` too, because Snakemake rebuilds a deleted intermediate file only
        when a job reading it runs, and a figure redrawn later would not find it."""
        L, reps = self.layout, range(self.reps)
        files = [*self.count_runs()["explore"], *self.count_runs()["reuse"],
                 *(f for group in self.curve_inputs(self.pairs).values() for f in group),
                 *(L.fig4_file(name) for name in ("command.json", "trajectory.parquet", "effect.json"))]
        files += [L.transfer(self.pair[p].source, r) for p in self.pairs if p not in L.reuse_files for r in reps]
        return sorted(set(files))

    def count_labels(self) -> dict:
        """Labels aligned with count_runs: [task, rep], or [the pair as the figures name it, rep]."""
        return {
            "explore": [[t, r] for t in self.tasks_of(self.pairs) for r in range(self.reps)],
            "reuse": [[self.pair[p].arrow, r] for p in self.pairs for r in range(self.reps)],
        }

    def shapes(self) -> list[list[str]]:
        """[task, object shape] of each task: the claims find cube -> ball and ball -> cube by it."""
        return [[t, json.loads(self.task_json[t])["shape"]] for t in sorted(self.tasks)]

    def same_place(self, label) -> bool:
        a, b = (json.loads(self.task_json[t])["position_mm"] for t in self.pair[label])
        return [float(v) for v in a] == [float(v) for v in b]

    def similar_pairs(self) -> list[str]:
        """Pairs where the paper expects reuse to help (a different object at the same place)."""
        return [p for p in self.pairs if self.pair[p].source != self.pair[p].target and self.same_place(p)]

    def dissimilar_pairs(self) -> list[str]:
        return [p for p in self.pairs if not self.same_place(p)]

    def arrows(self, pairs) -> list[str]:
        return [self.pair[p].arrow for p in pairs]

    # -- figure provenance --------------------------------------------------------------------
    def figure_config_hash(self, pairs, extra=None, styled=True) -> str:
        """Hash of every config value a figure over these pairs depends on (not of the whole file)."""
        tasks = self.tasks_of(pairs)
        return canonical_hash({
            "algorithm": self.algorithm_params(),
            "repetitions": self.reps,
            "seeds": self.config["seeds"],
            "tasks": {t: self.task_json[t] for t in tasks},
            "backends": {t: self.tasks[t]["backend"] for t in tasks},
            "pairs": sorted(pairs),
            "style": self.style_params() if styled else None,
            "extra": extra,
        })

    def stage_hashes_of(self, kind="curves") -> dict:
        return {s: self.stage_hash[s] for s in FIGURE_STAGES[kind]}

    def figure_stage_params(self, kind="curves") -> dict:
        """The plots' own hash, and the combined and per-stage hashes of a kind of figure."""
        return dict(
            stage_hash=self.stage_hash["plots"],
            pipeline_hash=canonical_hash(self.stage_hashes_of(kind)),
            stage_hashes=json.dumps(self.stage_hashes_of(kind), sort_keys=True),
        )

    def figure_params(self, pairs, fig, styled=True, **extra) -> dict:
        """The plain-typed params every figure rule shares (no style for tables)."""
        return dict(
            fig=fig,
            config_hash=self.figure_config_hash(pairs, {"fig": fig, **extra}, styled),
            **self.figure_stage_params(FIGURE_KIND.get(fig, "curves")),
            **(self.style_params() if styled else {}),
        )

    def single_run_figure_params(self, fig) -> dict:
        """Fig. 4 and Fig. 7 show one repetition of one pair: their params, names included."""
        label, rep = self.fig_ref(fig)
        pair = self.pair[label]
        return dict(
            **self.figure_params([label], fig=fig, repetition=rep),
            source=pair.source,
            target=pair.target,
            title=pair.title,
            repetition=rep,
        )

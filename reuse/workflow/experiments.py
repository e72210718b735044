"""The two experiments after the paper's discussion (section VII): their runs, paths and params.

`learners` runs the pairs of its block under each learner kind; `abandon` runs its similar and
dissimilar pairs with plain reuse, with abandoning reuse (reuse.abandon on) and without reuse.
Neither is part of `all`. A run that is the same computation as one of the main experiment (the
main learner, the main reuse.abandon setting, a main pair or task) is the main experiment's own
file; every other run lives under the experiment's folder:

    <root>/<experiment>/<learner>/explore/<task>/rep<r>.parquet
    <root>/<experiment>/<learner>/transfer/<task>/rep<r>.parquet
    <root>/<experiment>/<learner>/<mode>/<source>-<target>/rep<r>.parquet    mode: reuse | reuse-abandoning
    <root>/<experiment>/<learner>/evaluate/<stage>/<name>/rep<r>.parquet     stage: explore or a mode
    <root>/plots/{learners,abandon}{,_claims}.*                               figures and tables
"""

from __future__ import annotations

from ..errors import ConfigError
from ..pairs import Pair
from .params import abandon_args, canonical_hash, learner_args

EXPERIMENTS = ("learners", "abandon")
PLAIN_MODE, ABANDON_MODE = "reuse", "reuse-abandoning"  # the REUSE modes (folder names)
FIGURE_EXTS = ("png", "svg", "provenance.json")
TABLE_EXTS = ("md", "json", "provenance.json")


def check(cfg: dict) -> None:
    """The experiments' pairs name simulated tasks of `tasks` (their runs are produced here)."""
    tasks = cfg["tasks"]
    blocks = {"learners": {"pairs": cfg["learners"]["pairs"]},
              "abandon": {k: cfg["abandon"][k] for k in ("similar", "dissimilar")}}
    for exp, lists in blocks.items():
        seen = set()
        for key, pairs in lists.items():
            for i, pair in enumerate(pairs):
                for end in ("source", "target"):
                    name = pair[end]
                    if name not in tasks:
                        raise ConfigError(f"key '{exp}.{key}.{i}.{end}': unknown task '{name}', expected one of "
                                          f"{sorted(tasks)}")
                    if tasks[name]["backend"] != "sim":
                        raise ConfigError(f"key '{exp}.{key}.{i}.{end}': task '{name}' has backend "
                                          f"{tasks[name]['backend']}, expected a sim task (the experiment runs it)")
                if Pair.of(pair) in seen:
                    raise ConfigError(f"key '{exp}.{key}.{i}': pair {pair['source']} -> {pair['target']} is listed twice")
                seen.add(Pair.of(pair))


class Experiments:
    """Paths, inputs and params of the `learners` and `abandon` targets over the main experiment E."""

    def __init__(self, E):
        check(E.config)
        self.E = E
        self.L = E.layout
        cfg = E.config
        self.learner = cfg["learner"]
        self.main_kind = self.learner["kind"]
        self.main_abandons = bool(cfg["reuse"]["abandon"]["enabled"])
        self.kinds = list(cfg["learners"]["kinds"])
        self.reps = {"learners": int(cfg["learners"]["repetitions"]), "abandon": int(cfg["abandon"]["repetitions"])}
        self.pairs = {"learners": [Pair.of(p) for p in cfg["learners"]["pairs"]]}
        self.similar = [Pair.of(p) for p in cfg["abandon"]["similar"]]
        self.dissimilar = [Pair.of(p) for p in cfg["abandon"]["dissimilar"]]
        self.pairs["abandon"] = self.similar + self.dissimilar
        self.pair = {p.label: p for ps in self.pairs.values() for p in ps}
        self.abandon_rule = cfg["reuse"]["abandon"]

    # -- where a run lives ---------------------------------------------------------------------
    def _own(self, exp, learner, *parts) -> str:
        return self.L._path(exp, learner, *parts)

    def _main_run(self, learner, task=None, pair=None, mode=PLAIN_MODE) -> bool:
        """Is this run the main experiment's computation (so its file)?"""
        if learner != self.main_kind:
            return False
        if pair is not None:
            return pair in self.E.pair and (mode == ABANDON_MODE) == self.main_abandons
        return task in self.E.sim_tasks

    def explore(self, exp, learner, task, rep) -> str:
        if self._main_run(learner, task=task):
            return self.L.explore(task, rep)
        return self._own(exp, learner, "explore", task, f"rep{int(rep)}.parquet")

    def transfer(self, exp, learner, task, rep) -> str:
        if self._main_run(learner, task=task):
            return self.L.transfer(task, rep)
        return self._own(exp, learner, "transfer", task, f"rep{int(rep)}.parquet")

    def reuse(self, exp, learner, mode, pair, rep) -> str:
        if self._main_run(learner, pair=pair, mode=mode):
            return self.L.reuse(pair, rep)
        return self._own(exp, learner, mode, pair, f"rep{int(rep)}.parquet")

    def evaluate(self, exp, learner, stage, name, rep) -> str:
        """Evaluation of an EXPLORE run (stage explore, name a task) or a REUSE run (stage a mode)."""
        main = (self._main_run(learner, task=name) if stage == "explore"
                else self._main_run(learner, pair=name, mode=stage))
        if main:
            return self.L.evaluate("explore" if stage == "explore" else "reuse", name, rep)
        return self._own(exp, learner, "evaluate", stage, name, f"rep{int(rep)}.parquet")

    def run(self, exp, learner, stage, name, rep) -> str:
        """The run an evaluation reads: EXPLORE of task `name` (stage explore) or REUSE of pair `name`."""
        if stage == "explore":
            return self.explore(exp, learner, name, rep)
        return self.reuse(exp, learner, stage, name, rep)

    def evaluated_task(self, stage, name) -> str:
        return name if stage == "explore" else self.pair[name].target

    def pattern(self, stage, *names) -> str:
        """An output pattern of the experiments' own rules (wildcards exp, learner, ...)."""
        return self.L._path("{exp}", "{learner}", stage, *names, "rep{rep}.parquet")

    # -- params --------------------------------------------------------------------------------
    def learner_args(self, kind) -> list[str]:
        return learner_args({**self.learner, "kind": kind})

    def abandon_args(self, mode) -> list[str]:
        return abandon_args({**self.abandon_rule, "enabled": mode == ABANDON_MODE})

    def learner_flags(self, kind) -> str:
        return " ".join(self.learner_args(kind))

    def abandon_flags(self, mode) -> str:
        return " ".join(self.abandon_args(mode))

    def task_json(self, name) -> str:
        return self.E.task_json[name]

    def explore_seed(self, rep) -> int:
        return self.E.explore_seed(rep)

    def reuse_seed(self, rep) -> int:
        return self.E.reuse_seed(rep)

    # -- the learners target -------------------------------------------------------------------
    def learner_inputs(self) -> dict:
        """Evaluations of every PLAIN_MODE run (pair, learner) and of EXPLORE on each target."""
        reps, pairs = range(self.reps["learners"]), self.pairs["learners"]
        targets = sorted({p.target for p in pairs})
        return {
            "reuse": [self.evaluate("learners", k, PLAIN_MODE, p.label, r) for k in self.kinds for p in pairs for r in reps],
            "explore": [self.evaluate("learners", k, "explore", t, r) for k in self.kinds for t in targets
                        for r in reps],
        }

    def learner_labels(self) -> dict:
        """Aligned with learner_inputs: [learner, source, target, rep] and [learner, target, rep]."""
        reps, pairs = range(self.reps["learners"]), self.pairs["learners"]
        targets = sorted({p.target for p in pairs})
        return {"reuse": [[k, *p, r] for k in self.kinds for p in pairs for r in reps],
                "explore": [[k, t, r] for k in self.kinds for t in targets for r in reps]}

    # -- the abandon target --------------------------------------------------------------------
    def abandon_inputs(self) -> dict:
        reps, pairs, k = range(self.reps["abandon"]), self.pairs["abandon"], self.main_kind
        targets = sorted({p.target for p in pairs})
        return {
            "reuse": [self.evaluate("abandon", k, PLAIN_MODE, p.label, r) for p in pairs for r in reps],
            "abandoning": [self.evaluate("abandon", k, ABANDON_MODE, p.label, r) for p in pairs for r in reps],
            "explore": [self.evaluate("abandon", k, "explore", t, r) for t in targets for r in reps],
            "runs_reuse": [self.reuse("abandon", k, PLAIN_MODE, p.label, r) for p in pairs for r in reps],
            "runs_abandoning": [self.reuse("abandon", k, ABANDON_MODE, p.label, r) for p in pairs for r in reps],
            "sources": [self.explore("abandon", k, p.source, r) for p in pairs for r in reps],
        }

    def abandon_labels(self) -> dict:
        """Aligned with abandon_inputs: [source, target, rep] per PLAIN_MODE input, [target, rep] per EXPLORE."""
        reps, pairs = range(self.reps["abandon"]), self.pairs["abandon"]
        targets = sorted({p.target for p in pairs})
        return {"reuse": [[*p, r] for p in pairs for r in reps], "explore": [[t, r] for t in targets for r in reps]}

    # -- figures, tables and their provenance --------------------------------------------------
    def outputs(self, exp) -> dict:
        """The figure, the claims table and the results fragment (docs/results.md section)."""
        return {"figure": {ext: self.L.plot(exp, ext) for ext in FIGURE_EXTS},
                "table": {ext: self.L.plot(f"{exp}_claims", ext) for ext in TABLE_EXTS},
                "fragment": self.L.plot(f"{exp}_results", "md")}

    def targets(self, exp) -> list[str]:
        out = self.outputs(exp)
        return list(out["figure"].values()) + list(out["table"].values()) + [out["fragment"]]

    def config_hash(self, exp, styled=True) -> str:
        labels = [p.label for p in self.pairs[exp]]
        cfg = self.E.config
        extra = {"experiment": exp, "block": cfg[exp], "early_window": self.E.plots["early_window"],
                 "learners": {k: self.learner_flags(k) for k in (self.kinds if exp == "learners" else [self.main_kind])},
                 "abandon": self.abandon_flags(ABANDON_MODE) if exp == "abandon" else None}
        tasks = sorted({t for p in self.pairs[exp] for t in p})
        return canonical_hash({
            "algorithm": self.E.algorithm_params(), "seeds": cfg["seeds"], "pairs": sorted(labels),
            "tasks": {t: self.E.task_json[t] for t in tasks},
            "style": self.E.style_params() if styled else None, "extra": extra})

    def inputs(self, exp) -> dict:
        return self.learner_inputs() if exp == "learners" else self.abandon_inputs()

    def results_params(self, exp) -> dict:
        """Params of the `<exp>_results` rule: everything scripts/<exp>.py reads."""
        labels = self.learner_labels() if exp == "learners" else self.abandon_labels()
        own = (dict(learners=self.kinds, pairs=[p.arrow for p in self.pairs["learners"]]) if exp == "learners"
               else dict(similar=[p.arrow for p in self.similar], dissimilar=[p.arrow for p in self.dissimilar],
                         target_tasks={p.arrow: self.task_json(p.target) for p in self.pairs["abandon"]}))
        return dict(**self.figure_params(exp), **own, reuse_labels=labels["reuse"], explore_labels=labels["explore"],
                    window=self.E.plots["early_window"], repetitions=self.reps[exp],
                    alpha=self.E.config[exp]["alpha"], n=self.E.n)

    def figure_params(self, exp, styled=True) -> dict:
        return dict(fig=exp, config_hash=self.config_hash(exp, styled), **self.E.figure_stage_params("curves"),
                    **(self.E.style_params() if styled else {}))

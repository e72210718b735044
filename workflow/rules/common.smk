# Shared helpers: config validation, task JSON, per-stage code versions, the file layout and the
# plain-typed params every rule gets. Rules live in the per-stage .smk files; functions live here.

import ast
import copy
import glob
import hashlib
import json
import os
import sys
from pathlib import Path

import jsonschema
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import Paramspace

REPO = Path(workflow.basedir).resolve()
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
from reuse.task import Task  # noqa: E402  (needs REPO on sys.path)
from reuse.errors import ReuseError  # noqa: E402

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


# -- config validation ----------------------------------------------------------------------


def _with_defaults(validator_class):
    """A validator that fills in each property's `default` before checking it."""
    check_properties = validator_class.VALIDATORS["properties"]

    def properties(validator, props, instance, schema):
        if isinstance(instance, dict):
            for name, sub in props.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
        yield from check_properties(validator, props, instance, schema)

    return jsonschema.validators.extend(validator_class, {"properties": properties})


def _key(path):
    return ".".join(str(p) for p in path) or "<top level>"


def config_error(key, message):
    """One line naming the key, and exit status 1, before any job (SystemExit: no traceback)."""
    return SystemExit(f"config error: key '{key}': {message}")


def validate_config(cfg):
    """Fill defaults and check types and ranges against the schema; one error names one key."""
    schema = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
    validator = _with_defaults(jsonschema.Draft202012Validator)(schema)
    errors = sorted(
        validator.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path))
    )
    if errors:
        error = jsonschema.exceptions.best_match(errors)
        path = list(error.absolute_path)
        if error.validator == "additionalProperties" and error.instance is not None:
            extra = sorted(
                set(error.instance) - set(error.schema.get("properties", {}))
            )
            raise config_error(
                _key(path + extra[:1]),
                f"unknown key (expected one of {sorted(error.schema['properties'])})",
            )
        raise config_error(_key(path), error.message)
    check_semantics(cfg)
    return cfg


def check_semantics(cfg):
    """What the schema cannot say: cross references, budgets, recorded runs on disk."""
    tasks, n, reps = cfg["tasks"], cfg["n"], cfg["repetitions"]
    if cfg["explore"]["k_boot"] > n:
        raise config_error(
            "explore.k_boot", f"{cfg['explore']['k_boot']} exceeds n = {n}"
        )
    for name, spec in tasks.items():
        if spec["backend"] == "hardware":
            if not spec.get("runs_dir"):
                raise config_error(
                    f"tasks.{name}.runs_dir",
                    "backend hardware needs a folder of recorded run files",
                )
            recorded_runs(spec["runs_dir"], f"tasks.{name}.runs_dir", reps)
    for i, pair in enumerate(cfg["pairs"]):
        for end in ("source", "target"):
            if pair[end] not in tasks:
                raise config_error(
                    f"pairs.{i}.{end}",
                    f"unknown task '{pair[end]}', expected one of {sorted(tasks)}",
                )
        target = tasks[pair["target"]]
        if target["backend"] == "hardware" and not pair.get("runs_dir"):
            raise config_error(
                f"pairs.{i}.runs_dir",
                f"target '{pair['target']}' has backend hardware, so its REUSE runs must be recorded: give runs_dir",
            )
        if pair.get("runs_dir"):
            recorded_runs(pair["runs_dir"], f"pairs.{i}.runs_dir", reps)
    labels = [pair_label(p) for p in cfg["pairs"]]
    if len(set(labels)) != len(labels):
        raise config_error("pairs", "a source -> target pair is listed twice")
    t0, t1 = cfg["plots"]["early_window"]
    if not t0 <= t1 <= n:
        raise config_error(
            "plots.early_window", f"[{t0}, {t1}] must satisfy t0 <= t1 <= n = {n}"
        )
    for fig in ("fig4", "fig6", "fig7"):
        ref = cfg["plots"][fig]
        for end in ("source", "target"):
            if ref[end] not in tasks:
                raise config_error(
                    f"plots.{fig}.{end}",
                    f"unknown task '{ref[end]}', expected one of {sorted(tasks)}",
                )
        if pair_label(ref) not in labels:
            raise config_error(
                f"plots.{fig}",
                f"pair {ref['source']} -> {ref['target']} is not in pairs",
            )
        if ref.get("repetition", 0) >= reps:
            raise config_error(
                f"plots.{fig}.repetition",
                f"{ref['repetition']} >= repetitions = {reps}",
            )
    if tasks[cfg["plots"]["fig4"]["target"]]["backend"] != "sim":
        raise config_error(
            "plots.fig4.target",
            "Fig. 4 re-executes a command, so its target must be a sim task",
        )
    sweep = cfg["sweep"]
    for i, pair in enumerate(sweep["pairs"]):
        for end in ("source", "target"):
            if pair[end] not in tasks:
                raise config_error(
                    f"sweep.pairs.{i}.{end}",
                    f"unknown task '{pair[end]}', expected one of {sorted(tasks)}",
                )
            if sweep["enabled"] and tasks[pair[end]]["backend"] != "sim":
                raise config_error(
                    f"sweep.pairs.{i}.{end}",
                    "the sweep runs EXPLORE, so it needs sim tasks",
                )
    for i, k in enumerate(sweep["k_boot"]):
        if k > n:
            raise config_error(f"sweep.k_boot.{i}", f"{k} exceeds n = {n}")


def recorded_runs(folder, key, reps):
    """The recorded run files of a folder, in name order; at least one per repetition."""
    files = sorted(glob.glob(os.path.join(folder, "*.parquet")))
    if not os.path.isdir(folder):
        raise config_error(key, f"folder '{folder}' does not exist")
    if len(files) < reps:
        raise config_error(
            key,
            f"folder '{folder}' holds {len(files)} run files (*.parquet), expected >= {reps}",
        )
    return files[:reps]


def task_json(name, spec):
    """The task as canonical JSON (sorted keys, every default explicit) for `--task`."""
    fields = {k: v for k, v in spec.items() if k not in ("backend", "runs_dir")}
    try:
        return Task.from_dict(
            {"name": name, **fields}, source=f"config tasks.{name}"
        ).to_json()
    except ReuseError as exc:
        raise SystemExit(f"config error: {exc}") from None


def pair_label(pair):
    return f"{pair['source']}-{pair['target']}"


def canonical_hash(value, length=16):
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:length]


# -- code versions --------------------------------------------------------------------------
# Each stage's code version hashes the source of the `reuse` modules it imports (transitively),
# so editing an algorithm reruns that stage and, through its outputs, what follows.
# `closure`: modules hashed with everything they import; `files`: hashed alone (the CLI modules
# import every stage lazily, so following their imports would tie all stages together).
_CLI = ["reuse.cli.learning", "reuse.cli", "reuse.__main__"]
STAGE_MODULES = {
    "explore": {
        "closure": ["reuse.exploration.runner", "reuse.environment"],
        "files": _CLI,
    },
    "transfer": {
        "closure": ["reuse.exploration.transfer", "reuse.runfiles"],
        "files": _CLI,
    },
    "reuse": {
        "closure": [
            "reuse.exploration.runner",
            "reuse.exploration.reuse",
            "reuse.environment",
        ],
        "files": _CLI,
    },
    "evaluate": {"closure": ["reuse.evaluation", "reuse.runfiles"], "files": _CLI},
    "episode": {
        "closure": ["reuse.environment", "reuse.trajectory", "reuse.dmp"],
        "files": ["reuse.cli.episode", "reuse.cli", "reuse.__main__"],
    },
    # the plot adapters too: Snakemake's code trigger sees a script's path, not its text
    "plots": {
        "closure": ["reuse.plots", "reuse.provenance", "reuse.trajectory"],
        "files": [],
        "paths": ["workflow/scripts/*.py"],
    },
}


def _module_file(name):
    base = REPO.joinpath(*name.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(name, path):
    """Names of the `reuse` modules a module imports (absolute or relative, any depth)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            found.add(target)
            found.update(
                f"{target}.{a.name}" for a in node.names
            )  # `from pkg import submodule`
    return {m for m in found if m == "reuse" or m.startswith("reuse.")}


def module_closure(names, files=()):
    """Files of the given modules, their parent packages' __init__ files and every `reuse`
    module they import; a package given by name stands for all its modules."""
    todo = [(n, True) for n in names]
    for n in names:
        path = _module_file(n)
        if path is None:
            raise WorkflowError(f"code version: module {n} not found under {REPO}")
        if path.name == "__init__.py":
            todo += [
                (f"{n}.{p.stem}", True)
                for p in path.parent.glob("*.py")
                if p.name != "__init__.py"
            ]
    todo += [(n, False) for n in files]
    found = {}
    while todo:
        name, follow = todo.pop()
        if name in found and (found[name][1] or not follow):
            continue
        path = _module_file(name)
        found[name] = (path, follow)
        if path is None:
            continue
        parts = name.split(".")
        todo.extend((".".join(parts[:i]), False) for i in range(1, len(parts)))
        if follow:
            todo.extend((m, True) for m in _imports(name, path))
    return sorted(str(p.relative_to(REPO)) for p, _ in found.values() if p is not None)


def code_version(stage):
    h = hashlib.sha256()
    spec = STAGE_MODULES[stage]
    extra = [
        str(p.relative_to(REPO))
        for g in spec.get("paths", ())
        for p in sorted(REPO.glob(g))
    ]
    for rel in module_closure(spec["closure"], spec["files"]) + extra:
        h.update(rel.encode() + b"\0" + (REPO / rel).read_bytes() + b"\0")
    return h.hexdigest()[:16]


# -- load the config ------------------------------------------------------------------------
validate_config(config)
N = int(config["n"])
REPS = int(config["repetitions"])
TASKS = config["tasks"]
PAIRS = [pair_label(p) for p in config["pairs"]]
PAIR = {pair_label(p): p for p in config["pairs"]}
TASK_JSON = {name: task_json(name, spec) for name, spec in TASKS.items()}
SIM_TASKS = sorted(name for name, spec in TASKS.items() if spec["backend"] == "sim")
HW_RUNS = {
    name: recorded_runs(spec["runs_dir"], f"tasks.{name}.runs_dir", REPS)
    for name, spec in TASKS.items()
    if spec["backend"] == "hardware"
}
RECORDED_REUSE = {
    pair_label(p): recorded_runs(p["runs_dir"], "pairs", REPS)
    for p in config["pairs"]
    if p.get("runs_dir")
}
CODE = {stage: code_version(stage) for stage in STAGE_MODULES}
PLOTS = config["plots"]
SWEEP = config["sweep"]


def _alternation(names):
    return "|".join(sorted(names)) if names else "(?!x)x"


wildcard_constraints:
    rep=r"\d+",
    task=_alternation(TASKS),
    simtask=_alternation(SIM_TASKS),
    pair=_alternation(PAIRS),
    fig=r"[a-z0-9_]+",


# -- file layout ----------------------------------------------------------------------------
# data/explore/<task>/rep<r>.parquet       EXPLORE run (or the recorded file of a hardware task)
# data/transfer/<task>/rep<r>.parquet      TRANSFER bins of that run
# data/reuse/<source>-<target>/rep<r>.parquet   REUSE run on the target with the source's bins
# data/evaluate/{explore,reuse}/...        e(t) and coverage of each run
# data/plots/                              figures, sidecars, claims


def explore_run(task, rep):
    rep = int(rep)
    if task in HW_RUNS:
        return HW_RUNS[task][rep]
    return f"data/explore/{task}/rep{rep}.parquet"


def reuse_run(pair, rep):
    rep = int(rep)
    if pair in RECORDED_REUSE:
        return RECORDED_REUSE[pair][rep]
    return f"data/reuse/{pair}/rep{rep}.parquet"


def eval_explore(task, rep):
    return f"data/evaluate/explore/{task}/rep{int(rep)}.parquet"


def eval_reuse(pair, rep):
    return f"data/evaluate/reuse/{pair}/rep{int(rep)}.parquet"


def targets_of(pairs):
    return sorted({PAIR[p]["target"] for p in pairs})


def curve_inputs(pairs):
    """Evaluations behind error/coverage curves: reuse runs of the pairs and EXPLORE on targets."""
    return {
        "reuse": [eval_reuse(p, r) for p in pairs for r in range(REPS)],
        "explore": [eval_explore(t, r) for t in targets_of(pairs) for r in range(REPS)],
    }


# -- params (plain Python types only) ---------------------------------------------------------


def explore_seed(w):
    return int(config["seeds"]["explore"]) + int(w.rep)


def reuse_seed(w):
    return int(config["seeds"]["reuse"]) + int(w.rep)


def learner_flags():
    """The learner's options as CLI flags (a plain string; null lwlr_k means the default)."""
    lr = config["learner"]
    flags = [] if lr["lwlr_k"] is None else [f"--lwlr-k {int(lr['lwlr_k'])}"]
    flags += [
        f"--inverse-maxiter {int(lr['inverse_maxiter'])}",
        f"--inverse-ftol {float(lr['inverse_ftol'])!r}",
        f"--inverse-gtol {float(lr['inverse_gtol'])!r}",
        f"--inverse-gradient {lr['inverse_gradient']}",
        f"--inverse-objective {lr['inverse_objective']}",
        f"--inverse-maxls {int(lr['inverse_maxls'])}",
        f"--saliency-weight {float(lr['saliency_weight'])!r}",
    ]
    return " ".join(flags)


def evaluation_flags():
    ev = config["evaluation"]
    flags = [
        f"--n-goals {int(ev['n_goals'])}",
        f"--coverage-radius-mm {float(ev['coverage_radius_mm'])!r}",
    ]
    if ev["test_seed"] is not None:
        flags.append(f"--test-seed {int(ev['test_seed'])}")
    return " ".join(flags)


def algorithm_params():
    """The docs/method.md section 1 values as plain scalars (for figure provenance)."""
    return {
        "n": N,
        "k_boot": int(config["explore"]["k_boot"]),
        "p_goal": float(config["explore"]["p_goal"]),
        "p_random": float(config["explore"]["p_random"]),
        "p_transfer": float(config["reuse"]["p_transfer"]),
        "grid_cells": int(config["grid"]["cells"]),
        "grid_saliency_cells": int(config["grid"]["saliency_cells"]),
        "n_goals": int(config["evaluation"]["n_goals"]),
        "coverage_radius_mm": float(config["evaluation"]["coverage_radius_mm"]),
        "test_seed": config["evaluation"]["test_seed"],
        "learner": learner_flags(),
    }


def style_params():
    return {k: PLOTS[k] for k in ("style", "context", "palette", "font_scale", "dpi")}


def figure_config_hash(pairs, extra=None, styled=True):
    """Hash of every config value a figure over these pairs depends on (not of the whole file)."""
    tasks = sorted({PAIR[p][end] for p in pairs for end in ("source", "target")})
    value = {
        "algorithm": algorithm_params(),
        "repetitions": REPS,
        "seeds": config["seeds"],
        "tasks": {t: TASK_JSON[t] for t in tasks},
        "backends": {t: TASKS[t]["backend"] for t in tasks},
        "pairs": sorted(pairs),
        "style": style_params() if styled else None,
        "extra": extra,
    }
    return canonical_hash(value)


# The stages behind each figure: its code version combines theirs, so an evaluation change does
# not touch Fig. 7 (drawn from runs) and an episode change touches only Fig. 4.
_RUN_STAGES = ["explore", "transfer", "reuse", "plots"]
FIGURE_STAGES = {
    "fig4": _RUN_STAGES + ["episode"],
    "fig7": _RUN_STAGES,
    "curves": _RUN_STAGES + ["evaluate"],
}


def figure_code_version(kind="curves"):
    return canonical_hash({s: CODE[s] for s in FIGURE_STAGES[kind]})


def stage_code_json(kind="curves"):
    return json.dumps({s: CODE[s] for s in FIGURE_STAGES[kind]}, sort_keys=True)


def style_json():
    return json.dumps(style_params(), sort_keys=True)


def fig_ref(fig):
    ref = PLOTS[fig]
    return pair_label(ref), int(ref.get("repetition", 0))


def curve_labels(pairs):
    """Labels aligned with curve_inputs: [source, target, rep] and [target, rep] lists."""
    return {
        "reuse": [
            [PAIR[p]["source"], PAIR[p]["target"], r]
            for p in pairs
            for r in range(REPS)
        ],
        "explore": [[t, r] for t in targets_of(pairs) for r in range(REPS)],
    }


def fig7_runs():
    """Fig. 7 shows one repetition: EXPLORE on the source, EXPLORE on the target, and REUSE."""
    pair, rep = fig_ref("fig7")
    ref = PAIR[pair]
    return {
        "source": explore_run(ref["source"], rep),
        "target": explore_run(ref["target"], rep),
        "reuse": reuse_run(pair, rep),
    }


def count_runs():
    """Every run of the main experiment, for the salient / total counts of the claims."""
    tasks = sorted({PAIR[p][end] for p in PAIRS for end in ("source", "target")})
    return {
        "explore": [explore_run(t, r) for t in tasks for r in range(REPS)],
        "reuse": [reuse_run(p, r) for p in PAIRS for r in range(REPS)],
    }


def count_labels():
    tasks = sorted({PAIR[p][end] for p in PAIRS for end in ("source", "target")})
    return {
        "explore": [t for t in tasks for r in range(REPS)],
        "reuse": [p for p in PAIRS for r in range(REPS)],
    }


def similar_pairs():
    """Pairs where the paper expects reuse to help (a different object at the same place)."""
    return [
        p for p in PAIRS if PAIR[p]["source"] != PAIR[p]["target"] and same_place(p)
    ]


def dissimilar_pairs():
    return [p for p in PAIRS if not same_place(p)]


def same_place(pair):
    a, b = (TASKS[PAIR[pair][end]]["position_mm"] for end in ("source", "target"))
    return [float(v) for v in a] == [float(v) for v in b]


FIGURE_STAGES_OF = {"fig4": "fig4", "fig7": "fig7"}


def figure_params(pairs, fig, styled=True, **extra):
    """The plain-typed params every figure rule shares (no style for tables)."""
    return dict(
        fig=fig,
        config_hash=figure_config_hash(pairs, {"fig": fig, **extra}, styled),
        code=CODE["plots"],
        code_all=figure_code_version(FIGURE_STAGES_OF.get(fig, "curves")),
        stage_code=stage_code_json(FIGURE_STAGES_OF.get(fig, "curves")),
        **(style_params() if styled else {}),
    )


def pair_arrow(pair):
    """The pair as the figures name it (source->target)."""
    return f"{PAIR[pair]['source']}->{PAIR[pair]['target']}"


FIGURE_NAMES = [
    "fig4_reused_command",
    "fig5_error",
    "fig6_robustness",
    "fig7_end_positions",
    "coverage",
]
FIGURES = [
    f"data/plots/{name}.{ext}"
    for name in FIGURE_NAMES
    for ext in ("png", "svg", "provenance.json")
] + [f"data/plots/claims.{ext}" for ext in ("md", "json", "provenance.json")]


# -- parameter sweep ------------------------------------------------------------------------
# One Paramspace over p_transfer x k_boot x grid for REUSE; EXPLORE (and so TRANSFER) depends on
# k_boot and grid only, so it gets the projected space and is shared by every p_transfer.
def _sweep_frame():
    import pandas as pd

    rows = [
        {"p_transfer": float(p), "k_boot": int(k), "grid": int(g)}
        for p in SWEEP["p_transfer"]
        for k in SWEEP["k_boot"]
        for g in SWEEP["grid"]
    ]
    return pd.DataFrame(rows, columns=["p_transfer", "k_boot", "grid"])


SWEEP_SPACE = Paramspace(_sweep_frame())
SWEEP_EXPLORE_SPACE = Paramspace(
    _sweep_frame()[["k_boot", "grid"]].drop_duplicates().reset_index(drop=True)
)
SWEEP_REPS = int(SWEEP["repetitions"])
SWEEP_PAIRS = [pair_label(p) for p in SWEEP["pairs"]]
SWEEP_PAIR = {pair_label(p): p for p in SWEEP["pairs"]}
SWEEP_TARGETS = [
    f"data/sweep/plots/sweep_summary.{ext}"
    for ext in ("png", "svg", "provenance.json", "csv")
]


def sweep_eval_inputs():
    reuse = [
        f"data/sweep/evaluate/reuse/{pair}/{point}/rep{r}.parquet"
        for pair in SWEEP_PAIRS
        for point in SWEEP_SPACE.instance_patterns
        for r in range(SWEEP_REPS)
    ]
    targets = sorted({SWEEP_PAIR[p]["target"] for p in SWEEP_PAIRS})
    explore = [
        f"data/sweep/evaluate/explore/{task}/{point}/rep{r}.parquet"
        for task in targets
        for point in SWEEP_EXPLORE_SPACE.instance_patterns
        for r in range(SWEEP_REPS)
    ]
    return {"reuse": reuse, "explore": explore}


def sweep_reuse_labels():
    return [
        [
            SWEEP_PAIR[pair]["source"],
            SWEEP_PAIR[pair]["target"],
            float(row.p_transfer),
            int(row.k_boot),
            int(row.grid),
            r,
        ]
        for pair in SWEEP_PAIRS
        for row in SWEEP_SPACE.dataframe.itertuples(index=False)
        for r in range(SWEEP_REPS)
    ]


def sweep_explore_labels():
    targets = sorted({SWEEP_PAIR[p]["target"] for p in SWEEP_PAIRS})
    return [
        [task, int(row.k_boot), int(row.grid), r]
        for task in targets
        for row in SWEEP_EXPLORE_SPACE.dataframe.itertuples(index=False)
        for r in range(SWEEP_REPS)
    ]


def sweep_config_hash():
    tasks = sorted(
        {SWEEP_PAIR[p][end] for p in SWEEP_PAIRS for end in ("source", "target")}
    )
    value = {
        "algorithm": algorithm_params(),
        "sweep": {k: SWEEP[k] for k in ("repetitions", "p_transfer", "k_boot", "grid")},
        "pairs": SWEEP_PAIRS,
        "seeds": config["seeds"],
        "tasks": {t: TASK_JSON[t] for t in tasks},
        "style": style_params(),
        "window": PLOTS["early_window"],
    }
    return canonical_hash(value)

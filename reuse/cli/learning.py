"""`reuse explore | transfer | reuse | evaluate`: the learning stages the workflow chains.

Every parameter of docs/method.md section 1 is a flag defaulting to the paper's value. Output files are
Parquet run files (docs/SCHEMAS.md) written atomically; explore and reuse journal each
interaction beside the output and continue from it with --resume.
"""

from __future__ import annotations

import argparse
import json
import logging
from pathlib import Path

import numpy as np

from ..errors import ConfigError, RunFileError
from ..learning.inverse import MAXLS, SALIENCY_WEIGHT
from ..learning.learners import LEARNERS
from ..learning.nn_mutate import MUTATION
from .guards import guarded

DEFAULTS = dict(n=1000, k_boot=300, p_goal=0.9, p_random=0.8, p_transfer=0.5, grid_cells=20,
                saliency_cells=2)


def _checked(convert, ok, expected: str):
    """An argparse type: `convert` the text, then require `ok`; the error says what was expected."""
    def parse(text: str):
        try:
            v = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return v
    return parse


_probability = _checked(float, lambda v: 0.0 <= v <= 1.0, "a probability in [0, 1]")
_positive_int = _checked(int, lambda v: v >= 1, "a positive integer")
_non_negative_int = _checked(int, lambda v: v >= 0, "an integer >= 0")
_fraction = _checked(float, lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]")
_positive_float = _checked(float, lambda v: v > 0 and np.isfinite(v), "a positive number")


def _task_args(p):
    p.add_argument("--task", required=True,
                   help="task name from the tasks file, or a task JSON object (what the workflow passes)")
    p.add_argument("--tasks-file", default=None, help="tasks file for task names (default config/tasks.yaml)")


def _grid_args(p, what):
    p.add_argument("--grid-cells", type=_positive_int, default=DEFAULTS["grid_cells"],
                   help=f"cells per displacement axis (dx, dy) of the {what} grid over S (default 20)")
    p.add_argument("--saliency-cells", type=_positive_int, default=DEFAULTS["saliency_cells"],
                   help="cells along the saliency axis; effects in the top cell are salient (default 2)")


def _exploration_args(p, reuse: bool):
    _task_args(p)
    p.add_argument("--seed", type=int, required=True, help="seed of the run's numpy random Generator")
    p.add_argument("--n", type=_positive_int, default=DEFAULTS["n"], help="interactions (default 1000)")
    p.add_argument("--k-boot", type=_non_negative_int, default=DEFAULTS["k_boot"],
                   help="K_boot: first steps that are always motor (or reuse) babbling (default 300)")
    p.add_argument("--p-goal", type=_probability, default=DEFAULTS["p_goal"],
                   help="p_goal: probability of goal babbling after K_boot (default 0.9)")
    p.add_argument("--p-random", type=_probability, default=DEFAULTS["p_random"],
                   help="p_random: probability that a goal is uniform in S rather than in a "
                        "salient grid cell (default 0.8)")
    if reuse:
        p.add_argument("--p-transfer", type=_probability, default=DEFAULTS["p_transfer"],
                       help="p_transfer: probability that a motor-babbling step reuses a binned "
                            "source command (default 0.5)")
    _grid_args(p, "goal-babbling")
    p.add_argument("--lwlr-k", type=_positive_int, default=None,
                   help="LWLR neighbours (default 2 d_M + 1 = 53)")
    p.add_argument("--inverse-maxiter", type=_positive_int, default=500,
                   help="L-BFGS-B maxiter of the inverse model (default 500, the original setup)")
    p.add_argument("--inverse-ftol", type=_positive_float, default=1e-5,
                   help="L-BFGS-B ftol (default 1e-5, the original setup)")
    p.add_argument("--inverse-gtol", type=_positive_float, default=1e-3,
                   help="L-BFGS-B gtol (default 1e-3, the original setup)")
    p.add_argument("--inverse-gradient", choices=("analytic", "finite-difference"), default="analytic",
                   help="gradient of the LWLR prediction: exact Jacobian, or finite differences as in "
                        "the original setup (default analytic; same reach, see benchmarks)")
    p.add_argument("--inverse-maxls", type=_positive_int, default=MAXLS,
                   help=f"L-BFGS-B line-search evaluations per iteration (default {MAXLS}); the LWLR surface "
                        "jumps where its neighbour set changes and a line search across a jump spends all of them")
    p.add_argument("--inverse-objective", choices=("squared", "norm"), default="squared",
                   help="minimise the squared error (default; smooth at the goal) or its norm")
    p.add_argument("--saliency-weight", type=_positive_float, default=SALIENCY_WEIGHT,
                   help=f"weight of the saliency residual in the inverse objective (default {SALIENCY_WEIGHT:g}, "
                        "the original code's 0/1000 saliency scale; 1 weighs contact like 1 mm)")
    p.add_argument("--learner", choices=tuple(LEARNERS), default="lwlr-lbfgsb",
                   help="the learner: lwlr-lbfgsb (the paper's LWLR + L-BFGS-B, default) or nn-mutate "
                        "(nearest effect's command, perturbed uniformly)")
    p.add_argument("--mutation", type=_fraction, default=MUTATION,
                   help=f"nn-mutate: half-width of the uniform perturbation, as a fraction of each motor "
                        f"range (default {MUTATION:g})")
    if reuse:
        p.add_argument("--abandon", action="store_true",
                       help="stop reuse babbling for the rest of the run when fewer than a fraction of the "
                            "first reused commands were salient (off by default: the paper's algorithm)")
        p.add_argument("--abandon-window", type=_positive_int, default=30,
                       help="reuse steps observed before deciding (default 30)")
        p.add_argument("--abandon-min-salient-fraction", type=_fraction, default=0.1,
                       help="reuse is kept when at least this fraction of those steps was salient (default 0.1)")
    p.add_argument("--out", required=True, metavar="RUN.parquet", help="run file to write")
    p.add_argument("--resume", action="store_true",
                   help="continue from the journal RUN.parquet.journal of a killed run")
    p.add_argument("--backend", choices=("sim", "hardware"), default="sim",
                   help="sim: pybullet scene; hardware: the hybrid setup (arm on the bus, virtual object)")
    p.add_argument("--port", default=None, help="serial port of the servo bus (hardware backend)")
    p.add_argument("--hardware-config", default="config/hardware.yaml",
                   help="hardware description (hardware backend, default config/hardware.yaml)")


def register(sub):
    e = sub.add_parser("explore", help="EXPLORE a task: motor then goal babbling (paper Algorithm 1)",
                       description="Run EXPLORE(A, K_boot, p_goal, p_random) for n interactions and write a "
                                   "run file with one row per interaction.")
    _exploration_args(e, reuse=False)
    e.set_defaults(func=run_explore)

    t = sub.add_parser("transfer", help="TRANSFER: bin a source run's commands by effect cell (Algorithm 2)",
                       description="Group the source run's motor commands into the non-empty cells of the "
                                   "sensory grid over (dx, dy, saliency) and write the bins file.")
    t.add_argument("--source", required=True, metavar="RUN.parquet", help="source run file")
    t.add_argument("--out", required=True, metavar="BINS.parquet", help="bins file to write")
    _grid_args(t, "TRANSFER")
    t.set_defaults(func=run_transfer)

    r = sub.add_parser("reuse", help="REUSE source bins while exploring a target task (Algorithm 3)",
                       description="Run REUSE(B, bins, K_boot, p_goal, p_transfer, p_random) for n "
                                   "interactions and write a run file.")
    r.add_argument("--bins", required=True, metavar="BINS.parquet", help="bins file from `reuse transfer`")
    _exploration_args(r, reuse=True)
    r.set_defaults(func=run_reuse)

    v = sub.add_parser("evaluate", help="e(t) and coverage of a run on the task's fixed test goals",
                       description="Nearest-neighbour evaluation (paper V-C): e(t) over the task's 150 "
                                   "test goals and the coverage of salient effects, at the ticks "
                                   "1-5, 10, 15, 20, then every 25.")
    _task_args(v)
    v.add_argument("--run", required=True, metavar="RUN.parquet", help="run file to evaluate")
    v.add_argument("--out", required=True, metavar="EVAL.parquet", help="evaluation file to write")
    v.add_argument("--n-goals", type=_positive_int, default=150, help="test goals (default 150)")
    v.add_argument("--test-seed", type=int, default=None,
                   help="seed of the test goals (default: derived from the task name, same for every run)")
    v.add_argument("--coverage-radius-mm", type=_positive_float, default=12.5,
                   help="disc radius of the coverage measure (default 12.5 mm)")
    v.add_argument("--reexecute", action="store_true",
                   help="execute each nearest neighbour's command again instead of using its recorded "
                        "effect (identical in simulation)")
    v.set_defaults(func=run_evaluate)


# -- handlers -------------------------------------------------------------------------------

def _setup_logging():
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")


def _task(args):
    from ..task import resolve_task

    return resolve_task(args.task, args.tasks_file)


def _task_inputs(args) -> list:
    """The tasks file is an input when the task came by name."""
    if args.task.strip().startswith("{"):
        return []
    import os

    from ..task import DEFAULT_TASKS_FILE

    if args.tasks_file:
        return [Path(args.tasks_file)]
    rel = os.path.relpath(DEFAULT_TASKS_FILE)  # the repo-relative name when run from the repo
    return [Path(rel if not rel.startswith("..") else DEFAULT_TASKS_FILE)]


def _environment(args, task):
    if args.backend == "hardware":
        from ..hardware.hybrid import make_hybrid_environment

        # the hybrid backend's own per-interaction journal (arm logs, captures) beside the output,
        # one folder per run so that runs sharing an output folder never mix
        out = Path(args.out).resolve()
        # a fresh run archives an old journal instead of answering from it; --resume reuses it
        return make_hybrid_environment(task, args.hardware_config, port=args.port,
                                       journal_dir=str(out.with_name(out.name + ".hardware")),
                                       resume=bool(getattr(args, "resume", False)))
    if args.port is not None:
        raise ConfigError("--port is only used with --backend hardware")
    from ..environment import SimEnvironment

    return SimEnvironment(task)


def _params(args, reuse: bool):
    from ..exploration.explore import ExplorationParams

    return ExplorationParams(
        n=args.n, k_boot=args.k_boot, p_goal=args.p_goal, p_random=args.p_random,
        p_transfer=args.p_transfer if reuse else ExplorationParams.p_transfer,
        grid_cells=args.grid_cells, saliency_cells=args.saliency_cells, lwlr_k=args.lwlr_k,
        inverse_maxiter=args.inverse_maxiter, inverse_ftol=args.inverse_ftol,
        inverse_gtol=args.inverse_gtol, inverse_gradient=args.inverse_gradient,
        inverse_objective=args.inverse_objective, inverse_maxls=args.inverse_maxls,
        saliency_weight=args.saliency_weight, learner=args.learner, mutation=args.mutation,
        **({"abandon": args.abandon, "abandon_window": args.abandon_window,
            "abandon_min_salient_fraction": args.abandon_min_salient_fraction} if reuse else {}))


@guarded()
def run_explore(args) -> int:
    from ..exploration.runner import run_to_file

    _setup_logging()
    task = _task(args)
    params = _params(args, reuse=False)
    env = _environment(args, task)
    run_to_file("explore", env, params, args.seed, args.out, inputs=_task_inputs(args), resume=args.resume)
    return 0


def load_reuse_bins(path, motor_bounds):
    """ReuseBins from a bins file, checked against the target motor space."""
    from ..exploration.reuse import ReuseBins
    from ..runfiles import motor_columns, read_bins

    b = read_bins(path, motor_dim=motor_bounds.shape[0])
    X = b.columns["commands"]
    out = (X < motor_bounds[:, 0]) | (X > motor_bounds[:, 1])
    if out.any():
        row, col = map(int, np.argwhere(out)[0])
        raise RunFileError(f"{path}: column '{motor_columns(X.shape[1])[col]}' row {row} is {X[row, col]!r}, "
                           f"expected a value in the target motor space [{motor_bounds[col, 0]:g}, "
                           f"{motor_bounds[col, 1]:g}]")
    return ReuseBins(b.columns["bin_id"], b.columns["source_row"], X)


@guarded("--bins")
def run_reuse(args) -> int:
    from ..exploration.runner import run_to_file

    _setup_logging()
    task = _task(args)
    params = _params(args, reuse=True)
    env = _environment(args, task)
    bins = load_reuse_bins(args.bins, np.asarray(env.motor_bounds, float))
    run_to_file("reuse", env, params, args.seed, args.out, bins=bins,
                inputs=[Path(args.bins)] + _task_inputs(args), resume=args.resume)
    return 0


@guarded("--source")
def run_transfer(args) -> int:
    from ..exploration.transfer import transfer_bins
    from ..runfiles import make_metadata, read_run, write_bins

    run = read_run(args.source)
    if run.n == 0:
        raise RunFileError(f"{args.source}: has no rows, expected at least one interaction to bin")
    task = run.meta["task"]
    bounds = _sensory_bounds(args.source, task)
    cells = (args.grid_cells, args.grid_cells, args.saliency_cells)
    bins = transfer_bins(run.columns["commands"], run.columns["effects"], bounds, cells)
    meta = make_metadata("bins", "bins", task=task,
                         params={"grid_cells": args.grid_cells, "saliency_cells": args.saliency_cells,
                                 "sensory_bounds": bounds.tolist()},
                         seed=run.meta.get("seed"), backend=run.meta["backend"], inputs=[args.source],
                         n_bins=bins.n_bins, source_rows=run.n)
    write_bins(bins.bin_id, bins.cells, bins.source_row, bins.commands, args.out, meta)
    return 0


def _sensory_bounds(path, task: dict) -> np.ndarray:
    from ..task import Task

    try:
        return np.asarray(Task.from_dict(task, source=f"{path}: metadata 'task'").sensory_bounds, float)
    except ConfigError as exc:
        raise RunFileError(str(exc)) from None


@guarded("--run")
def run_evaluate(args) -> int:
    from .. import evaluation as ev
    from ..runfiles import make_metadata, read_run, write_evaluation

    task = _task(args)
    run = read_run(args.run)
    if run.meta["task"] != json.loads(json.dumps(task.to_dict())):
        raise RunFileError(f"{args.run}: metadata field 'task' is task {run.meta['task'].get('name')!r} "
                           f"({'other values' if run.meta['task'].get('name') == task.name else 'another task'}),"
                           f" expected the --task {task.name!r} exactly")
    if run.n == 0:
        raise RunFileError(f"{args.run}: has no rows, expected at least one interaction")
    seed = ev.test_goal_seed(task.name) if args.test_seed is None else args.test_seed
    goals = ev.test_goals(task.sensory_bounds, args.n_goals, seed)
    result = ev.evaluate(run.columns["effects"], goals, radius_mm=args.coverage_radius_mm)
    errors = result["errors"]
    if args.reexecute:
        if run.meta["backend"] != "sim":
            raise RunFileError(f"{args.run}: metadata field 'backend' is {run.meta['backend']!r}, expected "
                               f"'sim' for --reexecute (only the simulation can run a command again)")
        from ..environment import SimEnvironment

        errors = ev.reexecute_errors(SimEnvironment(task), run.columns["commands"], goals, result["rows"])
    meta = make_metadata("evaluation", "evaluation", task=task.to_dict(),
                         params={"n_goals": args.n_goals, "test_seed": seed,
                                 "coverage_radius_mm": args.coverage_radius_mm, "reexecute": args.reexecute},
                         seed=run.meta.get("seed"), backend=run.meta["backend"],
                         inputs=[args.run] + _task_inputs(args), test_goals=goals.tolist(),
                         run_kind=run.meta["kind"])
    write_evaluation(result["t"], errors.mean(1), np.median(errors, 1), result["coverage_mm2"], args.out, meta)
    return 0

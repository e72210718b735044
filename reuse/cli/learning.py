"""`reuse explore | transfer | reuse | evaluate`: the learning stages the workflow chains.

Every parameter of docs/method.md section 1 is a flag defaulting to the paper's value. Output files are
Parquet run files (docs/SCHEMAS.md) written atomically; explore and reuse journal each
interaction beside the output and continue from it with --resume.
"""

from __future__ import annotations

import argparse
import logging
from dataclasses import fields
from pathlib import Path

import numpy as np

from ..evaluation import COVERAGE_RADIUS_MM, N_TEST_GOALS
from ..exploration.explore import REUSE_ONLY, ExplorationParams
from ..learning.inverse import GRADIENTS, OBJECTIVES
from ..learning.learners import LEARNERS
from .guards import guarded

# every flag's default is the ExplorationParams field's (the one place it is written)
D = {f.name: f.default for f in fields(ExplorationParams)}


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


def _expect_seed_arg(p, what, flag="--expect-seed"):
    p.add_argument(flag, type=int, default=None, metavar="SEED",
                   help=f"refuse {what} whose recorded seed is not SEED (the workflow passes the seed its "
                        "config gives the run, so a file put in another's place is not consumed)")


def _param(p, flag: str, kind, text: str, after: str = "") -> None:
    """An option whose default is the ExplorationParams field of its name, said at the end of its help."""
    default = D[flag[2:].replace("-", "_")]
    p.add_argument(flag, type=kind, default=default, help=f"{text} (default {default:g}{after})")


def _task_args(p):
    p.add_argument("--task", required=True,
                   help="task name from the tasks file, or a task JSON object (what the workflow passes)")
    p.add_argument("--tasks-file", default=None, help="tasks file for task names (default config/tasks.yaml)")


def _grid_args(p, what):
    p.add_argument("--grid-cells", type=_positive_int, default=D["grid_cells"],
                   help=f"cells per displacement axis (dx, dy) of the {what} grid over S "
                        f"(default {D['grid_cells']})")
    p.add_argument("--saliency-cells", type=_positive_int, default=D["saliency_cells"],
                   help="cells along the saliency axis; effects in the top cell are salient "
                        f"(default {D['saliency_cells']})")


def _exploration_args(p, reuse: bool):
    _task_args(p)
    p.add_argument("--seed", type=int, required=True, help="seed of the run's numpy random Generator")
    _param(p, "--n", _positive_int, "interactions")
    _param(p, "--k-boot", _non_negative_int, "K_boot: first steps that are always motor (or reuse) babbling")
    _param(p, "--p-goal", _probability, "p_goal: probability of goal babbling after K_boot")
    _param(p, "--p-random", _probability,
           "p_random: probability that a goal is uniform in S rather than in a salient grid cell")
    if reuse:
        _param(p, "--p-transfer", _probability,
               "p_transfer: probability that a motor-babbling step reuses a binned source command")
    _grid_args(p, "goal-babbling")
    p.add_argument("--lwlr-k", type=_positive_int, default=D["lwlr_k"],
                   help="LWLR neighbours (default 2 d_M + 1 = 53)")
    _param(p, "--inverse-maxiter", _positive_int, "L-BFGS-B maxiter of the inverse model", ", the original setup")
    _param(p, "--inverse-ftol", _positive_float, "L-BFGS-B ftol", ", the original setup")
    _param(p, "--inverse-gtol", _positive_float, "L-BFGS-B gtol", ", the original setup")
    p.add_argument("--inverse-gradient", choices=GRADIENTS, default=D["inverse_gradient"],
                   help="gradient of the LWLR prediction: exact Jacobian, or finite differences as in "
                        "the original setup (default analytic; same reach, see benchmarks)")
    p.add_argument("--inverse-maxls", type=_positive_int, default=D["inverse_maxls"],
                   help=f"L-BFGS-B line-search evaluations per iteration (default {D['inverse_maxls']}); the LWLR surface "
                        "jumps where its neighbour set changes and a line search across a jump spends all of them")
    p.add_argument("--inverse-objective", choices=OBJECTIVES, default=D["inverse_objective"],
                   help="minimise the squared error (default; smooth at the goal) or its norm")
    p.add_argument("--saliency-weight", type=_positive_float, default=D["saliency_weight"],
                   help=f"weight of the saliency residual in the inverse objective (default {D['saliency_weight']:g}, "
                        "the original code's 0/1000 saliency scale; 1 weighs contact like 1 mm)")
    p.add_argument("--learner", choices=tuple(LEARNERS), default=D["learner"],
                   help="the learner: lwlr-lbfgsb (the paper's LWLR + L-BFGS-B, default) or nn-mutate "
                        "(nearest effect's command, perturbed uniformly)")
    p.add_argument("--mutation", type=_fraction, default=D["mutation"],
                   help=f"nn-mutate: half-width of the uniform perturbation, as a fraction of each motor "
                        f"range (default {D['mutation']:g})")
    if reuse:
        p.add_argument("--abandon", action="store_true",
                       help="stop reuse babbling for the rest of the run when fewer than a fraction of the "
                            "first reused commands were salient (off by default: the paper's algorithm)")
        _param(p, "--abandon-window", _positive_int, "reuse steps observed before deciding")
        _param(p, "--abandon-min-salient-fraction", _fraction,
               "reuse is kept when at least this fraction of those steps was salient")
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
    _expect_seed_arg(t, "a source run")
    t.set_defaults(func=run_transfer)

    r = sub.add_parser("reuse", help="REUSE source bins while exploring a target task (Algorithm 3)",
                       description="Run REUSE(B, bins, K_boot, p_goal, p_transfer, p_random) for n "
                                   "interactions and write a run file.")
    r.add_argument("--bins", required=True, metavar="BINS.parquet", help="bins file from `reuse transfer`")
    _expect_seed_arg(r, "bins", "--expect-source-seed")
    _exploration_args(r, reuse=True)
    r.set_defaults(func=run_reuse)

    v = sub.add_parser("evaluate", help="e(t) and coverage of a run on the task's fixed test goals",
                       description="Nearest-neighbour evaluation (paper V-C): e(t) over the task's 150 "
                                   "test goals and the coverage of salient effects, at the ticks "
                                   "1-5, 10, 15, 20, then every 25.")
    _task_args(v)
    v.add_argument("--run", required=True, metavar="RUN.parquet", help="run file to evaluate")
    v.add_argument("--out", required=True, metavar="EVAL.parquet", help="evaluation file to write")
    v.add_argument("--n-goals", type=_positive_int, default=N_TEST_GOALS, help=f"test goals (default {N_TEST_GOALS})")
    v.add_argument("--test-seed", type=int, default=None,
                   help="seed of the test goals (default: derived from the task name, same for every run)")
    v.add_argument("--coverage-radius-mm", type=_positive_float, default=COVERAGE_RADIUS_MM,
                   help=f"disc radius of the coverage measure (default {COVERAGE_RADIUS_MM:g} mm)")
    v.add_argument("--reexecute", action="store_true",
                   help="execute each nearest neighbour's command again instead of using its recorded "
                        "effect (identical in simulation)")
    _expect_seed_arg(v, "a run")
    v.set_defaults(func=run_evaluate)


# -- handlers -------------------------------------------------------------------------------

def _setup_logging():
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")


def _task(args):
    from ..sim.task import resolve_task

    return resolve_task(args.task, args.tasks_file)


def _task_inputs(args) -> list:
    """The tasks file is an input when the task came by name."""
    if args.task.strip().startswith("{"):
        return []
    import os

    from ..sim.task import DEFAULT_TASKS_FILE

    if args.tasks_file:
        return [Path(args.tasks_file)]
    rel = os.path.relpath(DEFAULT_TASKS_FILE)  # the repo-relative name when run from the repo
    return [Path(rel if not rel.startswith("..") else DEFAULT_TASKS_FILE)]


def _environment(args, task):
    from ..stages.functions import make_environment

    return make_environment(task, args.backend, out=args.out, hardware_config=args.hardware_config,
                            port=args.port, resume=bool(getattr(args, "resume", False)))


def _params(args, reuse: bool) -> ExplorationParams:
    """The run's parameters: every ExplorationParams field has a flag of the same name
    (the REUSE-only ones on `reuse` only)."""
    return ExplorationParams(**{name: getattr(args, name) for name in D if reuse or name not in REUSE_ONLY})


@guarded()
def run_explore(args) -> int:
    from ..stages.functions import explore_to_file
    from ..store.parquetio import forgo_pandas

    forgo_pandas()
    _setup_logging()
    task = _task(args)
    params = _params(args, reuse=False)
    explore_to_file(_environment(args, task), params, args.seed, args.out, inputs=_task_inputs(args),
                    resume=args.resume)
    return 0


@guarded("--bins")
def run_reuse(args) -> int:
    from ..stages.functions import reuse_to_file
    from ..store.parquetio import forgo_pandas

    forgo_pandas()
    _setup_logging()
    task = _task(args)
    params = _params(args, reuse=True)
    reuse_to_file(_environment(args, task), params, args.seed, args.bins, args.out, inputs=_task_inputs(args),
                  resume=args.resume, expect_source_seed=args.expect_source_seed)
    return 0


@guarded("--source")
def run_transfer(args) -> int:
    from ..stages.functions import transfer_to_file
    from ..store.parquetio import forgo_pandas

    forgo_pandas()
    transfer_to_file(args.source, args.out, args.grid_cells, args.saliency_cells, expect_seed=args.expect_seed)
    return 0


GOAL_JSON_BYTES = 64  # at most, for one test goal [dx, dy, 1.0] in the evaluation file's metadata


def _check_evaluation_size(args) -> None:
    """Refuse, before any work, test goals that could be held neither in memory nor in the file."""
    from ..errors import CommandError
    from ..evaluation import check_size
    from ..store.parquetio import METADATA_MAX_BYTES, row_count
    from ..files.safefile import size_text

    what = f"--n-goals {args.n_goals}"
    check_size(args.n_goals, row_count(args.run), what)
    if args.n_goals * GOAL_JSON_BYTES > METADATA_MAX_BYTES:
        raise CommandError(f"{what} needs up to {size_text(args.n_goals * GOAL_JSON_BYTES)} of metadata for its goals, "
                           f"more than the {size_text(METADATA_MAX_BYTES)} a file holds (expected at most "
                           f"{METADATA_MAX_BYTES // GOAL_JSON_BYTES} goals)")


@guarded("--run")
def run_evaluate(args) -> int:
    from ..stages.functions import evaluate_to_file
    from ..store.parquetio import forgo_pandas

    forgo_pandas()
    _check_evaluation_size(args)
    evaluate_to_file(_task(args), args.run, args.out, n_goals=args.n_goals, test_seed=args.test_seed,
                     coverage_radius_mm=args.coverage_radius_mm, reexecute=args.reexecute,
                     inputs=_task_inputs(args), expect_seed=args.expect_seed)
    return 0

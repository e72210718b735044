"""The learning stages as functions, from input files to the output file: EXPLORE, TRANSFER,
REUSE and the evaluation (paper Algorithms 1-3 and section V-C). The command line
(reuse/cli/learning.py) only turns arguments into these calls; anything else can import them.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from ..errors import ConfigError, RunFileError
from ..exploration.explore import ExplorationParams

log = logging.getLogger(__name__)


def make_environment(task, backend: str = "sim", *, out=None, hardware_config="config/hardware.yaml",
                     port=None, resume: bool = False):
    """The environment a run executes commands in: the pybullet scene, or the hybrid hardware setup."""
    if backend == "hardware":
        from ..hardware.hybrid import make_hybrid_environment

        # the hybrid backend's own per-interaction journal (arm logs, captures) beside the output,
        # one folder per run so that runs sharing an output folder never mix
        out = Path(out).resolve()
        # a fresh run archives an old journal instead of answering from it; resume reuses it
        return make_hybrid_environment(task, hardware_config, port=port,
                                       journal_dir=str(out.with_name(out.name + ".hardware")), resume=resume)
    if port is not None:
        raise ConfigError("--port is only used with --backend hardware")
    from ..sim.environment import SimEnvironment

    return SimEnvironment(task)


def explore_to_file(env, params: ExplorationParams, seed: int, out, *, inputs=(), resume: bool = False) -> Path:
    """EXPLORE on ``env``, written to the run file ``out`` (journalled, resumable)."""
    from .runner import run_to_file

    return run_to_file("explore", env, params, seed, out, inputs=inputs, resume=resume)


def load_reuse_bins(path, motor_bounds, expect_source_seed: int | None = None):
    """ReuseBins from a bins file, checked against the target motor space (and, when given, made
    from the source run of that seed)."""
    from ..store.provenance import check_seed
    from ..store.runfiles import motor_columns, read_bins
    from ..exploration.reuse import ReuseBins

    b = read_bins(path, motor_dim=motor_bounds.shape[0])
    check_seed(path, b.meta, expect_source_seed)
    X = b.columns["commands"]
    outside = (X < motor_bounds[:, 0]) | (X > motor_bounds[:, 1])
    if outside.any():
        row, col = map(int, np.argwhere(outside)[0])
        raise RunFileError(f"{path}: column '{motor_columns(X.shape[1])[col]}' row {row} is {X[row, col]!r}, "
                           f"expected a value in the target motor space [{motor_bounds[col, 0]:g}, "
                           f"{motor_bounds[col, 1]:g}]")
    return ReuseBins(b.columns["bin_id"], b.columns["source_row"], X)


def reuse_to_file(env, params: ExplorationParams, seed: int, bins_path, out, *, inputs=(),
                  resume: bool = False, expect_source_seed: int | None = None) -> Path:
    """REUSE on ``env`` with the bins file ``bins_path``, written to the run file ``out``."""
    from .runner import run_to_file

    bins = load_reuse_bins(bins_path, np.asarray(env.motor_bounds, float), expect_source_seed)
    return run_to_file("reuse", env, params, seed, out, bins=bins, inputs=[Path(bins_path), *inputs],
                       resume=resume)


def _sensory_bounds(path, task: dict) -> np.ndarray:
    from ..sim.task import Task

    try:
        return np.asarray(Task.from_dict(task, source=f"{path}: metadata 'task'").sensory_bounds, float)
    except ConfigError as exc:
        raise RunFileError(str(exc)) from None


def transfer_to_file(source, out, grid_cells: int = ExplorationParams.grid_cells,
                     saliency_cells: int = ExplorationParams.saliency_cells, *,
                     expect_seed: int | None = None) -> Path:
    """TRANSFER: the source run's commands binned by effect cell, written to the bins file ``out``."""
    from ..store.provenance import check_seed
    from ..store.runfiles import make_metadata, read_run, write_bins
    from ..exploration.transfer import transfer_bins

    run = read_run(source)
    check_seed(source, run.meta, expect_seed)
    if run.n == 0:
        raise RunFileError(f"{source}: has no rows, expected at least one interaction to bin")
    task = run.meta["task"]
    bounds = _sensory_bounds(source, task)
    bins = transfer_bins(run.columns["commands"], run.columns["effects"], bounds,
                         (grid_cells, grid_cells, saliency_cells))
    meta = make_metadata("bins", "bins", task=task,
                         params={"grid_cells": grid_cells, "saliency_cells": saliency_cells,
                                 "sensory_bounds": bounds.tolist()},
                         seed=run.meta.get("seed"), backend=run.meta["backend"], inputs=[source],
                         n_bins=bins.n_bins, source_rows=run.n)
    return write_bins(bins.bin_id, bins.cells, bins.source_row, bins.commands, out, meta)


def evaluate_to_file(task, run_path, out, *, n_goals: int, test_seed: int | None, coverage_radius_mm: float,
                     reexecute: bool = False, inputs=(), expect_seed: int | None = None) -> Path:
    """e(t) and coverage of the run file ``run_path`` on the task's fixed test goals."""
    from .. import evaluation as ev
    from ..store.provenance import check_seed
    from ..store.runfiles import make_metadata, read_run, write_evaluation

    run = read_run(run_path)
    check_seed(run_path, run.meta, expect_seed)
    if run.meta["task"] != json.loads(json.dumps(task.to_dict())):
        raise RunFileError(f"{run_path}: metadata field 'task' is task {run.meta['task'].get('name')!r} "
                           f"({'other values' if run.meta['task'].get('name') == task.name else 'another task'}),"
                           f" expected the --task {task.name!r} exactly")
    if run.n == 0:
        raise RunFileError(f"{run_path}: has no rows, expected at least one interaction")
    seed = ev.test_goal_seed(task.name) if test_seed is None else test_seed
    goals = ev.test_goals(task.sensory_bounds, n_goals, seed)
    result = ev.evaluate(run.columns["effects"], goals, radius_mm=coverage_radius_mm)
    errors = result["errors"]
    if reexecute:
        if run.meta["backend"] != "sim":
            raise RunFileError(f"{run_path}: metadata field 'backend' is {run.meta['backend']!r}, expected "
                               f"'sim' for --reexecute (only the simulation can run a command again)")
        from ..sim.environment import SimEnvironment

        errors = ev.reexecute_errors(SimEnvironment(task), run.columns["commands"], goals, result["rows"])
    meta = make_metadata("evaluation", "evaluation", task=task.to_dict(),
                         params={"n_goals": n_goals, "test_seed": seed,
                                 "coverage_radius_mm": coverage_radius_mm, "reexecute": reexecute},
                         seed=run.meta.get("seed"), backend=run.meta["backend"],
                         inputs=[run_path, *inputs], test_goals=goals.tolist(), run_kind=run.meta["kind"])
    return write_evaluation(result["t"], errors.mean(1), np.median(errors, 1), result["coverage_mm2"], out, meta)

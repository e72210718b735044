"""`reuse replay`: re-simulate the recorded marker paths of a run in another task's scene.

A hardware run keeps each interaction's captured marker path (run file columns marker_time_s,
marker_x/y/z). Replaying those paths in the scene of another task answers "what would these
very movements have done to that object" without moving the arm again, e.g. a ball run on
the cube (the paper's Fig. 4). The output is a run file (schema run, kind replay) with the
input's rows, commands, strategies, goals and marker paths and the target task's effects, so
TRANSFER and the evaluation read it like any other run.
"""

from __future__ import annotations

import numpy as np

from ..errors import RunFileError
from ..store.runfiles import Step, make_metadata, read_run, read_steps, write_run
from ..salience import salient
from ..sim.scene import run_marker_path
from ..sim.task import Task


def replay_steps(steps: list[Step], task: Task, prefilter: bool = True, source: str = "run") -> list[Step]:
    out = []
    for s in steps:
        if s.marker is None:
            raise RunFileError(f"{source}: row {s.t} has no marker path (marker_x is null), expected one "
                               f"for every row of a replayed run")
        time_s = np.asarray(s.marker["time_s"], float)
        marker = np.column_stack([np.asarray(s.marker[k], float) for k in ("x", "y", "z")])
        if time_s.size < 2 or marker.shape[0] != time_s.size or not np.isfinite(marker).all() \
                or np.any(np.diff(time_s) <= 0):
            raise RunFileError(f"{source}: row {s.t} marker path is malformed (expected increasing "
                               f"marker_time_s and finite marker_x/y/z of the same length)")
        result = run_marker_path(time_s, marker, task, prefilter=prefilter)
        out.append(Step(t=s.t, strategy=s.strategy, command=s.command, effect=np.asarray(result.effect, float),
                        truncated=s.truncated, goal=s.goal, source_row=s.source_row, marker=s.marker))
    return out


def replay_run(run_path, task: Task, out_path, prefilter: bool = True) -> dict:
    run = read_run(run_path)
    if "marker_x" not in run.table.column_names:
        raise RunFileError(f"{run_path}: column 'marker_x' is missing; only runs with marker path columns "
                           f"(hardware runs) can be replayed")
    steps = replay_steps(read_steps(run_path), task, prefilter, str(run_path))
    src = run.meta
    meta = make_metadata(
        "run", "replay", task=task.to_dict(), seed=src.get("seed"), backend=src["backend"], inputs=[run_path],
        params={"source_kind": src["kind"], "source_task": (src.get("task") or {}).get("name"),
                "source_params": src["params"], "prefilter": bool(prefilter)})
    write_run(steps, out_path, meta, motor_dim=run.columns["commands"].shape[1], marker_paths=True)
    return {"rows": len(steps), "salient": int(sum(bool(salient(s.effect[2])) for s in steps))}

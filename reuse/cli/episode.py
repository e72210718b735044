"""`reuse episode` and `reuse render`: one interaction of the simulated world."""

from __future__ import annotations

import json
import os
import stat
import sys

from ..errors import CommandError, ReuseError
from ..files.safefile import kind_of, read_text, why


def register(sub):
    p = sub.add_parser("episode", help="run one episode and print its effect as JSON",
                       description="Run one 26-parameter motor command in a task's scene and print "
                                   "the effect (dx, dy in mm, saliency) as JSON.")
    _common(p)
    p.add_argument("--record", metavar="OUT.parquet",
                   help="write the per-sample trajectory (time_s, q1..q6, marker_x/y/z, object_x/y/z)")
    p.add_argument("--no-prefilter", action="store_true",
                   help="full physics: no prefilter and no early stop (same effect, slower)")
    p.set_defaults(func=run_episode)

    r = sub.add_parser("render", help="render an episode as a 6-frame storyboard PNG and a GIF",
                       description="Render one episode with pybullet's CPU renderer, arm drawn.")
    _common(r)
    r.add_argument("--out", required=True, metavar="DIR", help="output folder for storyboard.png and episode.gif")
    r.add_argument("--frames", type=int, default=6, help="storyboard frames (default 6)")
    r.set_defaults(func=run_render)


def _common(p):
    p.add_argument("--task", required=True, help="task name from config/tasks.yaml, or a task JSON object")
    p.add_argument("--tasks-file", default=None, help="tasks file (default config/tasks.yaml)")
    p.add_argument("--command", required=True, metavar="FILE.json",
                   help="JSON file holding the 26 raw motor parameters (docs/method.md section 2 layout)")


COMMAND_MAX_BYTES = 2**20  # 26 numbers, with room for a note beside them


def load_command(path: str):
    text = read_text(path, COMMAND_MAX_BYTES, "command file", CommandError)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CommandError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except RecursionError:
        raise CommandError(f"{path}: JSON nested too deeply, expected a list of 26 numbers") from None
    if isinstance(data, dict) and "command" in data:
        data = data["command"]
    if not isinstance(data, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                             or v is None for v in data):
        raise CommandError(f"{path}: expected a JSON list of 26 numbers")
    return [float("nan") if v is None else v for v in data]


def _environment(args, prefilter=True):
    from ..robot.dmp import check_command
    from ..sim.environment import SimEnvironment
    from ..sim.task import resolve_task

    task = resolve_task(args.task, args.tasks_file)
    raw = load_command(args.command)
    try:
        command = check_command(raw)
    except CommandError as exc:
        raise CommandError(f"{args.command}: {exc}") from None
    return SimEnvironment(task, prefilter=prefilter, early_stop=prefilter), command


def run_episode(args) -> int:
    env, command = _environment(args, prefilter=not args.no_prefilter)
    outcome = env.execute(command, record=bool(args.record))
    if args.record:
        from ..store.trajectory import write_trajectory

        write_trajectory(outcome.recording, args.record, task=env.task, command=command,
                         truncated=outcome.truncated)
    dx, dy, sal = (float(v) for v in outcome.effect)
    print(json.dumps({"task": env.task.name, "dx": dx, "dy": dy, "saliency": sal,
                      "truncated": bool(outcome.truncated)}))
    return 0


def _check_folder(path) -> None:
    """--out of `render` is a folder (new or existing): not a file, a device or a loop of links."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise CommandError(f"{path}: cannot use it as the --out folder ({why(exc)})") from None
    if not stat.S_ISDIR(mode):
        raise CommandError(f"{path}: --out is {'a regular file' if stat.S_ISREG(mode) else kind_of(mode)}, "
                           f"expected a folder for the storyboard and the GIF")


def run_render(args) -> int:
    from ..sim.render import render_episode

    _check_folder(args.out)
    env, command = _environment(args)
    if args.frames < 1:
        raise ReuseError("--frames must be at least 1")
    paths = render_episode(env, command, args.out, frames=args.frames)
    for path in paths:
        print(path, file=sys.stdout)
    return 0

"""Simulated world timings, each beside its baseline measured in the same run.

    python benchmarks/bench_world.py [--n-contact 10000] [--quick] [--against REV]

Reports: median time of a non-contact episode (prefilter rejects it; DMP, self-collision and FK
included) and of a contact episode, each against the same episodes with the prefilter and early
stop disabled (full physics); and the contact rate of random motor babbling per task.

--against REV also times the same contact episodes on reuse/sim/scene.py as it was at git revision
REV (loaded from `git show` into a module at run time, nothing copied into the tree), one
episode after the other, so that both see the same machine load; and checks that both give the
same effects, bit for bit.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from reuse.robot import dmp
from reuse.sim.environment import SimEnvironment, marker_path
from reuse.sim.task import load_tasks

sys.path.insert(0, str(Path(__file__).resolve().parent))
from revision import alternate, module_at  # noqa: E402


def median_ms(fn, items, repeat=3):
    times = []
    for item in items:
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn(item)
            best = min(best, time.perf_counter() - t0)
        times.append(best)
    return 1e3 * float(np.median(times))


def side_by_side(task, commands, rev: str, repeat: int = 3) -> dict:
    """Contact episodes on today's scene and on the scene at `rev`, alternating, best of `repeat`."""
    from reuse.sim.scene import Scene

    other = module_at(rev, "reuse/sim/scene.py").Scene(task)
    here = Scene(task)
    paths = [marker_path(x) for x in commands]
    t_here, t_other, results = alternate(lambda p: here.run(p[0], p[2]), lambda p: other.run(p[0], p[2]), paths,
                                         repeat)
    same = all(np.array_equal(a.effect, b.effect) for a, b in results)
    here_ms, other_ms = 1e3 * float(np.median(t_here)), 1e3 * float(np.median(t_other))
    return {"revision": rev, "episodes": len(paths), "scene_run_ms": here_ms, "scene_run_at_revision_ms": other_ms,
            "ratio_to_revision": here_ms / other_ms, "summed_ratio_to_revision": float(sum(t_here) / sum(t_other)),
            "same_effects": same}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-contact", type=int, default=10000, help="random commands per task for contact rates")
    ap.add_argument("--episodes", type=int, default=60, help="episodes per timing")
    ap.add_argument("--quick", action="store_true", help="small sample sizes (smoke run)")
    ap.add_argument("--against", metavar="REV", default=None,
                    help="also time contact episodes on reuse/sim/scene.py at this git revision, side by side")
    args = ap.parse_args(argv)
    if args.quick:
        args.n_contact, args.episodes = 500, 10
    tasks = load_tasks()
    rng = np.random.default_rng(0)
    b = dmp.motor_bounds()
    fast = SimEnvironment(tasks["cube"])
    full = SimEnvironment(tasks["cube"], prefilter=False, early_stop=False)

    far, touch = [], []
    while len(far) < args.episodes or len(touch) < args.episodes:
        x = rng.uniform(b[:, 0], b[:, 1])
        t, q, m, _ = marker_path(x)
        if not fast.scene.can_touch(t, m):
            far.append(x)
        elif fast.execute(x).effect[2]:
            touch.append(x)
    far, touch = far[: args.episodes], touch[: args.episodes]

    report = {}
    report["non_contact_ms"] = median_ms(fast.execute, far)
    report["non_contact_full_physics_ms"] = median_ms(full.execute, far, repeat=1)
    report["contact_ms"] = median_ms(fast.execute, touch)
    report["contact_full_physics_ms"] = median_ms(full.execute, touch, repeat=1)
    report["max_effect_difference_vs_full_physics"] = float(max(
        np.abs(fast.execute(x).effect - full.execute(x).effect).max() for x in far + touch))
    parts = {
        "dmp_ms": median_ms(lambda x: dmp.joint_trajectories(x), far),
        "dmp+self_collision+fk_ms": median_ms(lambda x: marker_path(x), far),
    }
    report["non_contact_parts_ms(cumulative)"] = parts
    report["speedup_non_contact"] = report["non_contact_full_physics_ms"] / report["non_contact_ms"]
    report["speedup_contact"] = report["contact_full_physics_ms"] / report["contact_ms"]
    report["contact_real_time_factor"] = 10_000.0 / report["contact_ms"]

    if args.against:
        report["contact_scene_vs_revision"] = side_by_side(tasks["cube"], touch, args.against)

    rates = {}
    for name in ("cube", "ball", "cube2"):
        env = SimEnvironment(tasks[name])
        X = np.random.default_rng(1).uniform(b[:, 0], b[:, 1], size=(args.n_contact, dmp.MOTOR_DIM))
        rates[name] = float(np.mean([env.execute(x).effect[2] for x in X]))
    report[f"contact_rate_random_babbling(n={args.n_contact})"] = rates
    report["targets"] = {"non_contact_ms": 0.5, "contact_ms": 15.0}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()

"""Simulated world timings, each beside its baseline measured in the same run.

    python benchmarks/bench_world.py [--n-contact 10000] [--quick]

Reports: median time of a non-contact episode (prefilter rejects it; DMP, self-collision and FK
included) and of a contact episode, each against the same episodes with the prefilter and early
stop disabled (full physics); and the contact rate of random motor babbling per task.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from reuse import dmp
from reuse.environment import SimEnvironment, marker_path
from reuse.task import load_tasks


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-contact", type=int, default=10000, help="random commands per task for contact rates")
    ap.add_argument("--episodes", type=int, default=60, help="episodes per timing")
    ap.add_argument("--quick", action="store_true", help="small sample sizes (smoke run)")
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

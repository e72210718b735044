"""How EXPLORE and REUSE scale with the number of interactions n (up to the follow-up's 10 000).

    python benchmarks/bench_scaling.py                 # n = 1000, 2000, 5000, 10000 (~10-20 min)
    python benchmarks/bench_scaling.py --quick         # n = 100, 200, to check the script
    python benchmarks/bench_scaling.py --n 1000 10000  # any list of n

For each n, in a fresh process each (so that the peak memory is that run's): an EXPLORE run of
the cube task (seed 0, K_boot 300, the package defaults), then a REUSE run cube -> ball with the
bins of that EXPLORE run (seed 1000). Reported per run: the time per step split into the model
update (LWLR), the inverse query (L-BFGS-B on the LWLR, goal steps only) and the episode (DMP,
arm, pybullet); the inverse per goal step and the mean contact episode (a longer run babbles
goals, and so touches, more often: the per-step mix changes with n); the peak resident memory;
and the time of the nearest-neighbour evaluation of the run (e(t) and coverage at every tick).
The baseline of each figure is the same figure at the smallest n, measured in the same
invocation, first and again last (their mean; their difference is the machine's drift): the
goal is a per-step time at n = 10 000 of at most 2x that at n = 1000. One core: BLAS threads
pinned to 1. Results: printed, written to benchmarks/results/scaling.json and plotted in
benchmarks/results/scaling.png.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
PARTS = ("update", "inverse", "episode")


def _timed(record: dict, key: str, fn):
    def wrapper(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            record[key] += time.perf_counter() - t0
    return wrapper


def child(kind: str, n: int, source: str | None, out: str) -> dict:
    """One run in this process: time per part, peak memory, evaluation time."""
    import resource

    import numpy as np

    from reuse import evaluation as ev
    from reuse.sim.environment import SimEnvironment
    from reuse.exploration.explore import ExplorationParams, Explorer
    from reuse.stages.functions import load_reuse_bins
    from reuse.exploration.transfer import transfer_bins
    from reuse.store.runfiles import make_metadata, read_run, write_bins, write_run
    from reuse.sim.task import load_tasks

    tasks = load_tasks()
    task = tasks["cube" if kind == "explore" else "ball"]
    env = SimEnvironment(task)
    params = ExplorationParams(n=n, k_boot=min(300, n // 3))
    bins = None
    if kind == "reuse":
        run = read_run(source)
        b = transfer_bins(run.columns["commands"], run.columns["effects"], tasks["cube"].sensory_bounds)
        path = Path(out).with_suffix(".bins.parquet")
        write_bins(b.bin_id, b.cells, b.source_row, b.commands, path,
                   make_metadata("bins", "bins", task=tasks["cube"].to_dict(), params={}, seed=0, backend="sim",
                                 inputs=[source]))
        bins = load_reuse_bins(path, np.asarray(env.motor_bounds, float))
    env.execute(env.motor_bounds.mean(axis=1))  # load the compiled kernels before timing
    explorer = Explorer(env, params, np.random.default_rng(0 if kind == "explore" else 1000), bins=bins)
    spent = dict.fromkeys(PARTS, 0.0)
    learner = explorer.learner  # the configured learner: its update, and its inverse (with its prediction)
    learner.observe = _timed(spent, "update", learner.observe)
    learner.infer = _timed(spent, "inverse", learner.infer)
    execute, episodes = env.execute, []  # (seconds, touched) per episode

    def timed_execute(*args, **kwargs):
        t = time.perf_counter()
        outcome = execute(*args, **kwargs)
        episodes.append((time.perf_counter() - t, bool(outcome.effect[2])))
        spent["episode"] += episodes[-1][0]
        return outcome
    env.execute = timed_execute
    t0 = time.perf_counter()
    steps = explorer.run()
    total = time.perf_counter() - t0
    write_run(steps, out, make_metadata("run", kind, task=task.to_dict(), params=params.to_dict(kind), seed=0,
                                        backend="sim", inputs=[]), motor_dim=explorer.motor_bounds.shape[0])
    effects = np.array([s.effect for s in steps])
    goals = ev.test_goals(task.sensory_bounds, ev.N_TEST_GOALS, ev.test_goal_seed(task.name))
    t1 = time.perf_counter()
    ev.evaluate(effects, goals)
    evaluation = time.perf_counter() - t1
    goal_steps = sum(s.strategy.startswith("goal") for s in steps)
    return {"kind": kind, "n": n, "step_ms": 1e3 * total / n,
            **{f"{k}_ms_per_step": 1e3 * v / n for k, v in spent.items()},
            "other_ms_per_step": 1e3 * (total - sum(spent.values())) / n,
            "inverse_ms_per_goal_step": 1e3 * spent["inverse"] / max(goal_steps, 1), "goal_steps": goal_steps,
            # more goal babbling at larger n means more contact episodes, which cost more each
            "contact_episode_ms": 1e3 * float(np.mean([t for t, c in episodes if c] or [np.nan])),
            "other_episode_ms": 1e3 * float(np.mean([t for t, c in episodes if not c] or [np.nan])),
            "salient": int(effects[:, 2].sum()),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "evaluation_s": evaluation}


def run_child(kind, n, source, out) -> dict:
    cmd = [sys.executable, __file__, "--child", kind, "--n", str(n), "--out", str(out)]
    if source:
        cmd += ["--source", str(source)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def smallest_n_ms(rows: list, kind: str, n: int) -> tuple[float, float]:
    """Step times of the two runs at the smallest n: (first, again last)."""
    first, last = [r["step_ms"] for r in rows if r["kind"] == kind and r["n"] == n]
    return first, last


def baseline_ms(rows: list, kind: str, n: int) -> float:
    """The baseline: the mean step time of the two runs at the smallest n."""
    return sum(smallest_n_ms(rows, kind, n)) / 2


def plot(rows: list, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for kind, style in (("explore", "-o"), ("reuse", "--s")):
        sel = [r for r in rows if r["kind"] == kind and not r["again"]]
        ns = [r["n"] for r in sel]
        for part in PARTS + ("step",):
            key = "step_ms" if part == "step" else f"{part}_ms_per_step"
            axes[0].plot(ns, [r[key] for r in sel], style, label=f"{kind}: {part}")
        axes[1].plot(ns, [r["peak_rss_mb"] for r in sel], style, label=kind)
        axes[2].plot(ns, [r["evaluation_s"] for r in sel], style, label=kind)
    base = min(r["n"] for r in rows)
    ref = baseline_ms(rows, "explore", base)
    axes[0].axhline(2 * ref, color="grey", lw=0.8, ls=":", label=f"2x EXPLORE at n={base}")
    for ax, title, unit in zip(axes, ("time per step", "peak memory", "evaluation (e(t) + coverage)"),
                               ("ms", "MB", "s")):
        ax.set_xscale("log")
        ax.set_xlabel("interactions n")
        ax.set_ylabel(unit)
        ax.set_title(title)
    axes[0].legend(fontsize=6, ncol=2)
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1000, 2000, 5000, 10000], help="run lengths")
    ap.add_argument("--quick", action="store_true", help="n = 100, 200 (checks the script)")
    ap.add_argument("--child", choices=("explore", "reuse"), help=argparse.SUPPRESS)
    ap.add_argument("--source", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, args.n[0], args.source, args.out)))
        return
    ns = [100, 200] if args.quick else sorted(args.n)
    rows = []
    with tempfile.TemporaryDirectory(prefix="reuse-scaling-") as tmp:
        # the smallest n runs first and again last: the baseline is their mean, and their
        # difference shows how far this machine's speed drifted during the invocation
        for i, n in enumerate(ns + ns[:1]):
            again = i == len(ns)
            source = Path(tmp) / f"explore{n}{'-again' if again else ''}.parquet"
            for kind in ("explore", "reuse"):
                print(f"{kind} n={n}{' (again)' if again else ''} ...", flush=True)
                rows.append(run_child(kind, n, source if kind == "reuse" else None,
                                      source if kind == "explore" else Path(tmp) / f"reuse{n}.parquet"))
                rows[-1]["again"] = again
    base = {kind: baseline_ms(rows, kind, ns[0]) for kind in ("explore", "reuse")}
    for r in rows:
        r["step_over_smallest_n"] = r["step_ms"] / base[r["kind"]]
    header = (f"{'run':8s} {'n':>6s} {'step ms':>8s} {'x n0':>5s} {'update':>7s} {'inverse':>8s} {'episode':>8s} "
              f"{'other':>6s} {'inv/goal':>8s} {'contact':>8s} {'salient':>7s} {'peak MB':>8s} {'eval s':>7s}")
    print("\n" + header)
    for r in rows:
        name = r["kind"] + ("*" if r["again"] else "")
        print(f"{name:8s} {r['n']:6d} {r['step_ms']:8.2f} {r['step_over_smallest_n']:5.2f} "
              f"{r['update_ms_per_step']:7.3f} {r['inverse_ms_per_step']:8.2f} {r['episode_ms_per_step']:8.2f} "
              f"{r['other_ms_per_step']:6.2f} {r['inverse_ms_per_goal_step']:8.2f} {r['contact_episode_ms']:8.2f} "
              f"{r['salient'] / r['n']:7.2f} {r['peak_rss_mb']:8.0f} "
              f"{r['evaluation_s']:7.2f}")
    top = max(ns)
    print(f"(* the n = {ns[0]} run again, last; x n0 is against the mean of the two n = {ns[0]} runs)")
    for kind in ("explore", "reuse"):
        r = [x for x in rows if x["kind"] == kind and x["n"] == top and not x["again"]][0]
        first, last = smallest_n_ms(rows, kind, ns[0])
        print(f"{kind}: time per step at n = {top} is {r['step_over_smallest_n']:.2f}x that at n = {ns[0]} "
              f"(goal <= 2; the n = {ns[0]} run took {first:.2f} ms per step first, {last:.2f} last)")
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / "scaling.json"
    out.write_text(json.dumps({"n": ns, "cpu_count": os.cpu_count(), "load_average_1min": os.getloadavg()[0],
                               "runs": rows}, indent=1) + "\n")
    plot(rows, RESULTS / "scaling.png")
    print(f"written {out} and {RESULTS / 'scaling.png'}")


if __name__ == "__main__":
    main()

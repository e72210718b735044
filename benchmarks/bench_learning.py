"""Learning timings and results, each beside its baseline measured in the same run.

    python benchmarks/bench_learning.py [--stages inverse,reuse,error] [--seeds 10] [--quick] [--against REV]

inverse  At n = 1000 observations of a real cube EXPLORE run: median time per goal and reach
         error on the real scene (execute the inferred command) for
           nn-start   no optimisation: the nearest observed effect's command (the start point),
           fast       exact LWLR Jacobian, squared error, package defaults (maxls included),
           fast-maxlsK  the same with K line-search evaluations per iteration,
           analytic   exact Jacobian, norm objective,
           fd         finite-difference gradients, norm objective (original setup), fast LWLR,
           reference  finite differences, norm, plain reference LWLR (full sort, explicit pinv),
         over the same goals: half uniform in S, half in salient cells (the goal-babbling mix).
         --against REV: the package default ("fast") also on reuse/learning/lwlr.py as it was at
         git revision REV, goal by goal, alternating (both see the same machine load), and
         whether both infer the same commands bit for bit.
reuse    One whole 1000-step REUSE run cube -> ball (the package default parameters), against
         the baseline of executing the same 1000 commands only.
error    Over --seeds repetitions: the mean e(t) for t in 100..300 with and without reuse, for
         cube -> ball and cube -> cube2 (seeds as config/config.yaml: explore r, reuse 1000 + r).
Everything runs on one core (BLAS threads pinned to 1). Results: benchmarks/results/bench_learning.json.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from reuse import evaluation as ev  # noqa: E402
from reuse.sim.environment import SimEnvironment  # noqa: E402
from reuse.exploration.explore import ExplorationParams  # noqa: E402
from reuse.exploration.grid import SensoryGrid  # noqa: E402
from reuse.exploration.reuse import ReuseBins  # noqa: E402
from reuse.stages.runner import run_to_file  # noqa: E402
from reuse.exploration.transfer import transfer_bins  # noqa: E402
from reuse.learning.inverse import LBFGSBInverse, nearest_effect_index  # noqa: E402
from reuse.learning.lwlr import LWLRForwardModel  # noqa: E402
from reuse.store.runfiles import read_run  # noqa: E402
from reuse.salience import salient  # noqa: E402
from reuse.sim.task import load_tasks  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
sys.path.insert(0, str(ROOT / "benchmarks"))
from revision import alternate, module_at  # noqa: E402


class PlainLWLR:
    """The reference: the paper's formulas written plainly (full distances, full sort, pinv)."""

    def __init__(self, Xn, Y, k):
        self.Xn, self.Y, self.k = Xn, Y, k

    def predict_normalised(self, q):
        d = np.sqrt(((self.Xn - q) ** 2).sum(1))
        nb = np.argsort(d, kind="stable")[: self.k]
        sigma = d[nb].mean()
        w = np.exp(-d[nb] ** 2 / sigma**2)
        Xa = np.column_stack([np.ones(len(nb)), self.Xn[nb]])
        W = np.diag(w)
        beta = np.linalg.pinv(Xa.T @ W @ Xa) @ (Xa.T @ W @ self.Y[nb])
        return np.concatenate(([1.0], q)) @ beta


def reference_infer(model: PlainLWLR, Y, Xn, goal):
    start = Xn[nearest_effect_index(Y, goal)]
    res = minimize(lambda q: float(np.linalg.norm(goal - model.predict_normalised(q))), start,
                   method="L-BFGS-B", bounds=[(0.0, 1.0)] * Xn.shape[1],
                   options={"maxiter": 500, "ftol": 1e-5, "gtol": 1e-3})
    reference_infer.nfev = res.nfev
    return np.clip(res.x, 0, 1)


def source_run(tasks, seed, out_dir, task="cube", n=1000):
    path = out_dir / f"explore_{task}_{seed}_{n}.parquet"
    if not path.exists():
        run_to_file("explore", SimEnvironment(tasks[task]), ExplorationParams(n=n), seed, path, progress=False)
    return path


def inverse_side_by_side(model, X, Y, goals, rev: str, repeat: int = 3) -> dict:
    """CPU per goal of the package default inverse on today's LWLR `model` (fitted on X, Y) and
    on lwlr.py at `rev`, fitted on the same observations."""
    other = module_at(rev, "reuse/learning/lwlr.py").LWLRForwardModel(model.bounds).fit(X, Y)
    t_here, t_there, results = alternate(LBFGSBInverse(model).infer_normalised,
                                         LBFGSBInverse(other).infer_normalised, goals, repeat, time.process_time)
    same = all(np.array_equal(a, b) for a, b in results)
    out = {"revision": rev, "goals": len(goals), "median_ms_per_goal": 1e3 * float(np.median(t_here)),
           "median_ms_per_goal_at_revision": 1e3 * float(np.median(t_there)),
           "summed_ratio_to_revision": float(sum(t_here) / sum(t_there)), "same_commands": same}
    print(f"inverse fast vs lwlr.py at {rev}: median {out['median_ms_per_goal']:.2f} against "
          f"{out['median_ms_per_goal_at_revision']:.2f} ms/goal, summed ratio {out['summed_ratio_to_revision']:.2f}; "
          f"same commands bit for bit: {same}", flush=True)
    return out


def bench_inverse(tasks, out_dir, n_goals, against=None):
    run = read_run(source_run(tasks, 0, out_dir))
    X, Y = run.columns["commands"], run.columns["effects"]
    env = SimEnvironment(tasks["cube"])
    model = LWLRForwardModel(env.motor_bounds).fit(X, Y)
    Xn = model.X_normalised.copy()
    rng = np.random.default_rng(123)
    S = env.sensory_bounds
    grid = SensoryGrid(S[:2], [20, 20])
    cells = sorted({tuple(grid.index(y[:2])) for y in Y if salient(y[2])})
    half = n_goals // 2
    goals = [np.array([*rng.uniform(S[:2, 0], S[:2, 1]), 1.0]) for _ in range(half)]
    goals += [np.array([*grid.sample(rng, cells[rng.integers(len(cells))]), 1.0]) for _ in range(n_goals - half)]
    if against:
        return inverse_side_by_side(model, X, Y, goals, against)
    plain = PlainLWLR(Xn, Y, model.k)
    variants = {
        "nn-start": lambda g: Xn[nearest_effect_index(Y, g)].copy(),
        "fast": LBFGSBInverse(model, gradient="analytic", objective="squared").infer_normalised,
        **{f"fast-maxls{k}": LBFGSBInverse(model, maxls=k).infer_normalised for k in (10, 5, 3)},
        "analytic": LBFGSBInverse(model, gradient="analytic", objective="norm").infer_normalised,
        "fd": LBFGSBInverse(model, gradient="finite-difference", objective="norm", maxls=20).infer_normalised,
        "reference": lambda g: reference_infer(plain, Y, Xn, g),
    }
    out = {"n_observations": int(len(X)), "salient_observations": int(salient(Y[:, 2]).sum()),
           "goals": n_goals, "load_average_at_start": os.getloadavg()}
    for name, infer in variants.items():
        cpu, reach, pred, nfev = [], [], [], []
        for g in goals:
            best = np.inf  # best of 3 CPU times: the machine is shared; the reference is run once
            for _ in range(1 if name == "reference" else 3):
                t0 = time.process_time()
                qn = infer(g)
                best = min(best, time.process_time() - t0)
            cpu.append(best)
            owner = getattr(infer, "__self__", None)
            nfev.append(owner.last_result.nfev if owner is not None else getattr(reference_infer, "nfev", 0)
                        if name == "reference" else 0)
            effect = env.execute(model.denormalise(qn)).effect
            reach.append(float(np.linalg.norm(effect - g)))
            pred.append(float(np.linalg.norm(model.predict_normalised(qn) - g)))
        reach = np.array(reach)
        out[name] = {"load_average_after": os.getloadavg(), "median_ms_per_goal": 1e3 * float(np.median(cpu)), "mean_ms_per_goal": 1e3 * float(np.mean(cpu)),
                     "median_evaluations_per_goal": float(np.median(nfev)),
                     "reach_error_mean_mm": float(reach.mean()), "reach_error_median_mm": float(np.median(reach)),
                     "reach_error_mean_cell_goals_mm": float(reach[half:].mean()),
                     "reach_error_mean_random_goals_mm": float(reach[:half].mean()),
                     "predicted_error_mean_mm": float(np.mean(pred)), "reach_errors": reach.tolist()}
        print(f"inverse {name:12s}: median {out[name]['median_ms_per_goal']:8.2f} ms/goal ({np.median(nfev):5.0f} evaluations), reach error mean "
              f"{reach.mean():6.1f} mm (cell goals {reach[half:].mean():6.1f}, random goals "
              f"{reach[:half].mean():6.1f}), median {np.median(reach):6.1f} mm", flush=True)
    fast, ref = out["fast"], out["reference"]
    out["speedup_fast_vs_fd"] = out["fd"]["median_ms_per_goal"] / fast["median_ms_per_goal"]
    out["speedup_fast_vs_reference"] = ref["median_ms_per_goal"] / fast["median_ms_per_goal"]
    diff = np.array(fast["reach_errors"]) - np.array(out["fd"]["reach_errors"])
    out["fast_minus_fd_reach_mean_mm"] = float(diff.mean())
    out["fast_minus_fd_reach_sem_mm"] = float(diff.std(ddof=1) / np.sqrt(len(diff)))
    out["target_median_ms"] = 3.0
    out["fast_meets_target"] = fast["median_ms_per_goal"] <= 3.0
    out["fast_reaches_no_worse_than_fd"] = fast["reach_error_mean_mm"] <= out["fd"]["reach_error_mean_mm"] + \
        2 * out["fast_minus_fd_reach_sem_mm"]
    print(f"inverse: fast is {out['speedup_fast_vs_fd']:.0f}x fd and {out['speedup_fast_vs_reference']:.0f}x "
          f"reference; fast - fd reach = {diff.mean():+.1f} +/- {out['fast_minus_fd_reach_sem_mm']:.1f} mm",
          flush=True)
    return out


def bench_reuse(tasks, out_dir):
    src = read_run(source_run(tasks, 0, out_dir))
    bins = transfer_bins(src.columns["commands"], src.columns["effects"], SimEnvironment(tasks["cube"]).sensory_bounds)
    path = out_dir / "reuse_cube_ball_timing.parquet"
    env = SimEnvironment(tasks["ball"])
    t0, c0 = time.perf_counter(), time.process_time()
    run_to_file("reuse", env, ExplorationParams(), 1000, path, bins=ReuseBins.from_bins(bins), progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    run = read_run(path)
    env2 = SimEnvironment(tasks["ball"])
    c1 = time.process_time()
    for x in run.columns["commands"]:
        env2.execute(x)
    env_cpu = time.process_time() - c1
    strategies = {s: int((run.columns["strategy"] == s).sum()) for s in ("motor", "goal-random", "goal-cell", "reuse")}
    out = {"wall_s": wall, "cpu_s": cpu, "baseline_execute_only_cpu_s": env_cpu,
           "learning_overhead_cpu_s": cpu - env_cpu, "ratio_vs_execute_only": cpu / env_cpu,
           "target_s": 20.0, "meets_target": cpu <= 20.0, "strategies": strategies,
           "salient": int(salient(run.columns["effects"][:, 2]).sum())}
    print(f"reuse cube->ball 1000 steps: {cpu:.1f} s CPU ({wall:.1f} s wall); executing the same commands "
          f"alone: {env_cpu:.1f} s (ratio {cpu / env_cpu:.2f}); strategies {strategies}", flush=True)
    return out


def _early_error(path, task):
    run = read_run(path)
    goals = ev.test_goals(task.sensory_bounds, 150, ev.test_goal_seed(task.name))
    ticks = np.array([t for t in ev.evaluation_ticks(run.n) if 100 <= t <= 300])
    errors, _ = ev.nearest_neighbour_errors(run.columns["effects"], goals, ticks)
    return float(errors.mean(1).mean())


def bench_error(tasks, out_dir, seeds):
    out = {}
    for target in ("ball", "cube2"):
        with_r, without = [], []
        for r in range(seeds):
            src = read_run(source_run(tasks, r, out_dir))
            bins = transfer_bins(src.columns["commands"], src.columns["effects"],
                                 SimEnvironment(tasks["cube"]).sensory_bounds)
            path = out_dir / f"reuse_cube_{target}_{1000 + r}.parquet"
            if not path.exists():
                run_to_file("reuse", SimEnvironment(tasks[target]), ExplorationParams(), 1000 + r, path,
                            bins=ReuseBins.from_bins(bins), progress=False)
            with_r.append(_early_error(path, tasks[target]))
            without.append(_early_error(source_run(tasks, r, out_dir, task=target), tasks[target]))
            print(f"  cube->{target} seed {r}: with reuse {with_r[-1]:6.1f} mm, without {without[-1]:6.1f} mm",
                  flush=True)
        w, wo = np.array(with_r), np.array(without)
        d = w - wo
        out[f"cube->{target}"] = {
            "with_reuse_mm": w.tolist(), "without_reuse_mm": wo.tolist(),
            "mean_with_reuse_mm": float(w.mean()), "mean_without_reuse_mm": float(wo.mean()),
            "mean_difference_mm": float(d.mean()),
            "difference_sem_mm": float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else None,
        }
        print(f"e(t), t in 100..300, cube->{target} over {seeds} seeds: with reuse {w.mean():.1f} mm, without "
              f"{wo.mean():.1f} mm (difference {d.mean():+.1f} mm)", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stages", default="inverse,reuse,error", help="comma-separated: inverse, reuse, error")
    ap.add_argument("--goals", type=int, default=40, help="goals for the inverse timings (default 40)")
    ap.add_argument("--seeds", type=int, default=10, help="repetitions for the e(t) comparison (default 10)")
    ap.add_argument("--cache", default=str(RESULTS / "learning_runs"),
                    help="folder for the run files the stages share (reused when present)")
    ap.add_argument("--quick", action="store_true", help="fewer goals and seeds (smoke run)")
    ap.add_argument("--against", metavar="REV", default=None,
                    help="inverse stage: only the package default, beside lwlr.py at git revision REV")
    args = ap.parse_args(argv)
    if args.quick:
        args.goals, args.seeds = 10, 2
    tasks = load_tasks()
    out_dir = Path(args.cache)
    out_dir.mkdir(parents=True, exist_ok=True)
    stages = args.stages.split(",")
    report_path = RESULTS / "bench_learning.json"
    report = json.loads(report_path.read_text()) if report_path.exists() else {}
    if "inverse" in stages:
        key = "inverse_vs_revision" if args.against else "inverse"
        report[key] = bench_inverse(tasks, out_dir, args.goals, args.against)
    if "reuse" in stages:
        report["reuse_run"] = bench_reuse(tasks, out_dir)
    if "error" in stages:
        report["early_error"] = bench_error(tasks, out_dir, args.seeds)
    report_path.write_text(json.dumps(report, indent=1))
    print(f"wrote {report_path}")


if __name__ == "__main__":
    main()

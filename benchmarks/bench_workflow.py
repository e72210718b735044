"""Workflow timings and the paper's claims as measured.

    python benchmarks/bench_workflow.py              # full default `snakemake -j2 all` (slow)
    python benchmarks/bench_workflow.py --tiny       # the tiny config, to check the script

Measures, in a fresh working directory:
- the wall time of `snakemake -j2 all` (target <= 10 min, goal 5 min on 2 cores), with the
  breakdown by rule from Snakemake's own job start/end records, and as a ratio to a baseline
  measured in the same run: one 1000-step EXPLORE run of the cube task alone (so a loaded or
  slower machine shows up in both);
- the wall time of a no-op `snakemake -n` on the up-to-date tree (target <= 5 s), beside the
  bare `snakemake --version` start-up;
- the claims: early-error reduction for cube -> ball and ball -> cube, no harm for cube -> cube2,
  salient / total counts per strategy (from data/plots/claims.json).
Results: printed, and written to benchmarks/results/workflow.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "results"


def run(cmd, cwd, **kw):
    start = time.monotonic()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, **kw)
    elapsed = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit(f"failed: {' '.join(map(str, cmd))}\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}")
    return elapsed, proc


def snakemake(wd, *args, configs=()):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-d", str(wd), *args,
           "--workflow-profile", str(REPO / "workflow/profiles/default")]
    if configs:
        cmd += ["--configfile", *configs]
    return run(cmd, wd)


def per_rule(wd: Path) -> dict:
    """Job count, summed and longest job time per rule, from .snakemake/metadata."""
    jobs = {}
    for rec in (wd / ".snakemake/metadata").iterdir():
        data = json.loads(rec.read_text())
        # one record per output file; the job hash ties a job's outputs together
        key = (data["rule"], data.get("job_hash"))
        start, end = jobs.get(key, (data["starttime"], data["endtime"]))
        jobs[key] = (min(start, data["starttime"]), max(end, data["endtime"]))
    out = defaultdict(lambda: {"jobs": 0, "job_seconds": 0.0, "longest_s": 0.0})
    for (rule, _hash), (start, end) in jobs.items():
        dur = end - start
        r = out[rule]
        r["jobs"] += 1
        r["job_seconds"] += dur
        r["longest_s"] = max(r["longest_s"], dur)
    return dict(sorted(out.items(), key=lambda kv: -kv[1]["job_seconds"]))


def baseline_run(tmp: Path, n: int) -> float:
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    elapsed, _ = run([sys.executable, "-m", "reuse", "explore", "--task", "cube", "--seed", "0", "--n", str(n),
                      "--k-boot", str(min(300, n // 3)), "--out", str(tmp / "baseline.parquet")], tmp, env=env)
    return elapsed


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="use config/tiny.yaml (quick check of this script)")
    ap.add_argument("--workdir", type=Path, default=None, help="working directory (default: under benchmarks/results)")
    args = ap.parse_args(argv)

    RESULTS.mkdir(parents=True, exist_ok=True)
    wd = args.workdir or RESULTS / ("workflow_tiny" if args.tiny else "workflow_full")
    if wd.exists():
        shutil.rmtree(wd)
    (wd / "config").mkdir(parents=True)
    shutil.copy(REPO / "config/config.yaml", wd / "config/config.yaml")
    shutil.copy(REPO / "config/tiny.yaml", wd / "config/tiny.yaml")
    configs = ["config/tiny.yaml"] if args.tiny else []
    n = 60 if args.tiny else 1000

    print(f"baseline: one {n}-step EXPLORE run of cube, alone ...", flush=True)
    base = baseline_run(wd, n)
    print(f"  {base:.1f} s", flush=True)

    print("snakemake -j2 all ...", flush=True)
    wall, _ = snakemake(wd, "all", "-j2", configs=configs)
    print(f"  {wall:.1f} s", flush=True)
    rules = per_rule(wd)

    noop = []
    for _ in range(3):
        t, proc = snakemake(wd, "-n", configs=configs)
        assert "Nothing to be done" in proc.stdout + proc.stderr, "the tree is not up to date"
        noop.append(t)
    startup = statistics.median(run([sys.executable, "-m", "snakemake", "--version"], wd)[0] for _ in range(3))

    claims = json.loads((wd / "data/plots/claims.json").read_text())
    result = {
        "config": "tiny" if args.tiny else "default",
        "cpu_count": os.cpu_count(),
        "load_average_1min_after": os.getloadavg()[0],
        "all_wall_s": wall,
        "baseline_single_explore_s": base,
        "all_over_baseline": wall / base,
        "noop_dry_run_s": statistics.median(noop),
        "snakemake_startup_s": startup,
        "noop_over_startup": statistics.median(noop) / startup,
        "per_rule": rules,
        "claims": claims,
    }
    out = RESULTS / f"workflow{'_tiny' if args.tiny else ''}.json"
    out.write_text(json.dumps(result, indent=1) + "\n")

    print(f"\nsnakemake -j2 all: {wall:.0f} s wall ({wall / 60:.1f} min; target <= 10 min, goal 5), "
          f"{wall / base:.1f} x one {n}-step EXPLORE run alone ({base:.1f} s)")
    print(f"no-op snakemake -n: {statistics.median(noop):.2f} s (target <= 5 s); snakemake --version {startup:.2f} s")
    print("\nper rule: jobs, summed job time, longest job")
    for rule, r in rules.items():
        print(f"  {rule:18s} {r['jobs']:4d}  {r['job_seconds']:8.1f} s  {r['longest_s']:6.1f} s")
    print("\nclaims:")
    for v in claims["verdicts"]:
        print(f"  [{'holds' if v['holds'] else 'DOES NOT HOLD'}] {v['claim']}: {v['evidence']}")
    print("\nsalient / total per strategy (pooled over repetitions):")
    for name, per in claims["counts"].items():
        cells = ", ".join(f"{s} {v['salient']}/{v['total']} ({100 * v['rate']:.1f} %)" for s, v in per.items())
        print(f"  {name}: {cells}")
    print(f"\nwritten {out}; outputs in {wd}")


if __name__ == "__main__":
    main()

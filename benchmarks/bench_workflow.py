"""Workflow timings, where the CPU goes, and the paper's claims as measured.

    python benchmarks/bench_workflow.py                          # full default `snakemake -j2 all`
    python benchmarks/bench_workflow.py --baseline-rev REV       # ... beside the same run at git REV
    python benchmarks/bench_workflow.py --baseline-rev REV --baseline-paths reuse/sim/scene.py ...
                                                                 # ... beside HEAD with those files at REV
    python benchmarks/bench_workflow.py --baseline-rev HEAD --configfile FILE
                                                                 # a config choice beside the default
    python benchmarks/bench_workflow.py --tiny                   # config/tiny.yaml, to check the script

Each run starts from an empty working directory (a copy of config/), like a fresh clone, and
measures:
- the wall time of `snakemake -j2 all` (goal <= 5 min on 2 cores);
- per rule: jobs, summed job wall time, summed CPU time (user + system of every Python process
  the job started), and the shares of that CPU that went to process start-up, imports, Parquet
  I/O, episodes (DMP, arm, pybullet), the inverse model, the evaluation and the rest (from the
  package's opt-in accounting, REUSE_PROFILE_DIR, see reuse/profiling.py);
- the floor: the CPU of episodes, the inverse and the evaluation (the computation the results
  are made of) divided by the cores, the wall time a run would take with no start-up, no
  Parquet I/O, no scheduler and no idle core;
- the Snakemake scheduler's own CPU (its process, children excluded);
- the no-op `snakemake -n` on the up-to-date tree, beside the bare `snakemake --version`, and
  once more with SLURM client tools on PATH whose controller never answers (a fake scontrol);
- the claims (data/plots/claims.json): the seven claims' rows and salient / total counts per strategy;
- the start-up table: for each kind of stage process (explore, reuse, transfer, evaluate,
  episode, each figure script) the CPU per job of its start-up (the interpreter and every
  import, lazy ones included) beside the CPU of its work (the rest), from the same records. A
  tree whose jobs a fork server ran (the baseline aca53c8) shows them as served: a job's
  start-up is then its own short process's plus its fork's imports, and the server's own CPU
  is a line of its own.

The baseline, measured in the same invocation so that machine load shows up in both: with
--baseline-rev, the whole measurement again on the tree of that git revision (`git archive`, in
a temporary folder; a revision without reuse/profiling.py gives CPU totals without the split),
run first; without it, one 1000-step EXPLORE run of the cube task alone. Per-process CPU comes
from benchmarks/cpu_record/sitecustomize.py, which any revision loads. Results: printed, and
written to benchmarks/results/workflow[_tiny].json.
"""

from __future__ import annotations

import argparse
import base64
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections import defaultdict
from io import BytesIO
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "results"
RECORDER = Path(__file__).resolve().parent / "cpu_record"
CATEGORIES = ("startup", "imports", "parquet_io", "episode", "inverse", "evaluation", "other")
# The work the results themselves are made of: with no start-up, no I/O, no scheduler and the
# cores never idle, a run still takes this CPU divided by the cores.
COMPUTE = ("episode", "inverse", "evaluation")


def run(cmd, cwd, env=None):
    start = time.monotonic()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env)
    elapsed = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit(f"failed: {' '.join(map(str, cmd))}\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}")
    return elapsed, proc


def snakemake_cmd(tree: Path, wd: Path, *args, configs=()):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(tree / "Snakefile"), "-d", str(wd), *args]
    profile = tree / "workflow/profiles/default"
    if profile.exists():
        cmd += ["--workflow-profile", str(profile)]
    if configs:
        cmd += ["--configfile", *configs]
    return cmd


def job_outputs(wd: Path) -> dict:
    """{output path: (rule, job key, start, end)} from Snakemake's metadata records."""
    out = {}
    root = wd / ".snakemake/metadata"
    for rec in root.rglob("*"):
        if rec.is_dir() or rec.name.startswith("@"):
            continue
        parts = rec.relative_to(root).parts
        name = "".join(p.lstrip("@") for p in parts)
        path = base64.urlsafe_b64decode(name.encode()).decode()
        data = json.loads(rec.read_text())
        out[os.path.normpath(path)] = (data["rule"], data.get("job_hash"), data["starttime"], data["endtime"])
    return out


def _out_arg(argv: list) -> str | None:
    for flag in ("--out", "--output", "-o"):
        if flag in argv and argv.index(flag) + 1 < len(argv):
            return argv[argv.index(flag) + 1]
    return None


def per_rule(wd: Path, records: list, profiles: dict) -> dict:
    """Per rule: jobs, summed and longest job wall time, summed CPU and its split."""
    outputs = job_outputs(wd)
    jobs = {}
    for path, (rule, key, start, end) in outputs.items():
        s, e = jobs.get((rule, key), (start, end))[:2]
        jobs[(rule, key)] = (min(s, start), max(e, end))
    table = defaultdict(lambda: {"jobs": 0, "job_seconds": 0.0, "longest_s": 0.0, "cpu_s": 0.0,
                                 "processes": 0, "split_s": dict.fromkeys(CATEGORIES, 0.0)})
    for (rule, _key), (start, end) in jobs.items():
        r = table[rule]
        r["jobs"] += 1
        r["job_seconds"] += end - start
        r["longest_s"] = max(r["longest_s"], end - start)
    unmatched = defaultdict(float)  # jobs that name no output on the command line, by what ran
    for rec in records:
        out = _out_arg(rec["argv"])
        rule = outputs.get(os.path.normpath(os.path.join(str(wd), out)) if out else None, (None,))[0]
        if rule is None and out:
            rule = outputs.get(os.path.normpath(out), (None,))[0]
        if rule is None:
            unmatched[_what_ran(rec["argv"])] += rec["cpu_s"]
            continue
        r = table[rule]
        r["cpu_s"] += rec["cpu_s"]
        r["processes"] += 1
        for k, v in profiles.get(rec["pid"], {}).items():
            r["split_s"][k] += v
    result = dict(sorted(table.items(), key=lambda kv: -kv[1]["cpu_s"]))
    return result, dict(sorted(unmatched.items(), key=lambda kv: -kv[1]))


def _what_ran(argv: list) -> str:
    """'script NAME.py' for a Snakemake script: job, 'reuse SUBCOMMAND' for the CLI."""
    first = Path(argv[0]).name if argv else "?"
    if ".snakemake/scripts" in (argv[0] if argv else ""):
        return "script " + first.split(".", 1)[1]  # tmpXXXX.fig4.py -> fig4.py
    if first == "__main__.py" and len(argv) > 1:
        return f"{Path(argv[0]).parent.name} {argv[1]}"
    return first


def startup_table(records: list) -> dict:
    """Per kind of process: jobs, start-up and work CPU summed over its processes. Each job has
    one process of its own (`forked` false); a served job adds the fork that ran its command."""
    table = defaultdict(lambda: {"jobs": 0, "startup_s": 0.0, "work_s": 0.0})
    for rec in records:
        if "startup_s" not in rec:
            continue
        row = table[_what_ran(rec["argv"])]
        row["jobs"] += 0 if rec.get("forked") else 1
        row["startup_s"] += rec["startup_s"]
        row["work_s"] += max(0.0, rec["cpu_s"] - rec["startup_s"])
    return dict(sorted(table.items(), key=lambda kv: -kv[1]["startup_s"]))


def measure(tree: Path, wd: Path, configs: list, jobs: int) -> dict:
    """One fresh `snakemake -jN all` on `tree` in `wd`, then the no-op dry runs."""
    if wd.exists():
        shutil.rmtree(wd)
    shutil.copytree(tree / "config", wd / "config")
    record, profile_dir = wd / "cpu_record.jsonl", wd / "profile"
    env = {**os.environ, "REUSE_CPU_RECORD": str(record), "REUSE_PROFILE_DIR": str(profile_dir),
           "PYTHONPATH": os.pathsep.join([str(RECORDER), str(tree)])}
    cmd = snakemake_cmd(tree, wd, "all", f"-j{jobs}", configs=configs)
    start = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=wd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = proc.communicate()[0]
    wall = time.monotonic() - start
    if proc.returncode != 0:
        sys.exit(f"failed in {wd}: {' '.join(cmd)}\n{log[-4000:]}")
    records = [json.loads(line) for line in record.read_text().splitlines()]
    scheduler = next((r for r in records if r["pid"] == proc.pid), None)
    jobs_records = [r for r in records if r["pid"] != proc.pid]
    profiles = {}
    if profile_dir.exists():
        for p in profile_dir.iterdir():
            d = json.loads(p.read_text())
            profiles[d["pid"]] = d["categories"]
    rules, unmatched = per_rule(wd, jobs_records, profiles)

    quiet_env = {k: v for k, v in os.environ.items() if k not in ("REUSE_CPU_RECORD", "REUSE_PROFILE_DIR")}
    noop = []
    for _ in range(3):
        t, p = run(snakemake_cmd(tree, wd, "-n", configs=configs), wd, env=quiet_env)
        assert "Nothing to be done" in p.stdout + p.stderr, "the tree is not up to date"
        noop.append(t)
    with tempfile.TemporaryDirectory(prefix="reuse-slurm-clients-") as fake:
        # SLURM's client tools installed, no controller: an scontrol that never answers
        for tool in ("scontrol", "squeue", "sacct", "sinfo"):
            (Path(fake) / tool).write_text("#!/bin/sh\nsleep 60\n")
            (Path(fake) / tool).chmod(0o755)
        slurm_env = {**quiet_env, "PATH": os.pathsep.join([fake, os.environ.get("PATH", "")])}
        noop_slurm, _ = run(snakemake_cmd(tree, wd, "-n", configs=configs), wd, env=slurm_env)
    # the run's own output_dir (data/, or data/tiny/ for the tiny config of later revisions)
    claims = json.loads(min(wd.glob("data/**/plots/claims.json")).read_text())
    compute = sum(r["split_s"][k] for r in rules.values() for k in COMPUTE) if profiles else None
    return {"tree": str(tree), "all_wall_s": wall, "cpu_s_jobs": sum(r["cpu_s"] for r in jobs_records),
            "cpu_s_compute": compute, "compute_floor_s": compute / jobs if compute is not None else None,
            "cpu_s_scheduler": scheduler["cpu_s"] if scheduler else None,
            "cpu_s_jobs_without_output_argument": unmatched,
            "profiled_processes": len(profiles), "noop_dry_run_s": statistics.median(noop),
            "noop_dry_run_with_slurm_clients_s": noop_slurm,
            "per_rule": rules, "startup": startup_table(jobs_records), "claims": claims}


def export_tree(rev: str, into: Path, paths=()) -> Path:
    """The files of git revision `rev` (no .git), for a baseline run; with `paths`, the files
    of HEAD with only those paths taken from `rev` (to measure one change against the rest)."""
    def extract(r, only=()):
        data = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", r, *only],
                              capture_output=True, check=True).stdout
        with tarfile.open(fileobj=BytesIO(data)) as tar:
            tar.extractall(into, filter="data")
    if paths:
        extract("HEAD")
        for path in paths:  # a path absent at `rev` is absent in the baseline too
            target = into / path
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
        present = subprocess.run(["git", "-C", str(REPO), "ls-tree", "-r", "--name-only", rev, "--", *paths],
                                 capture_output=True, text=True, check=True).stdout.split()
        if present:
            extract(rev, present)
    else:
        extract(rev)
    return into


def baseline_explore(wd: Path, n: int) -> float:
    wd.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(REPO), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    def explore(steps, out):
        return run([sys.executable, "-m", "reuse", "explore", "--task", "cube", "--seed", "0", "--n", str(steps),
                    "--k-boot", str(min(300, steps // 3)), "--out", str(wd / out)], wd, env=env)[0]

    explore(3, "warm-up.parquet")  # a fresh tree builds its compiled kernels once: not part of a run
    return explore(n, "baseline.parquet")


def _ratio(a, b):
    return f"{a / b:.2f}x" if a is not None and b else "-"


def print_report(result: dict):
    now, base = result["current"], result.get("baseline_run")
    label = f"rev {result['baseline_rev']}" if base else "baseline"
    print(f"\nsnakemake -j{result['jobs']} all: {now['all_wall_s']:.0f} s wall ({now['all_wall_s'] / 60:.1f} min; "
          f"goal <= 5 min)", end="")
    if base:
        print(f"; {label}: {base['all_wall_s']:.0f} s ({_ratio(now['all_wall_s'], base['all_wall_s'])})")
    else:
        print(f"; {now['all_wall_s'] / result['baseline_single_explore_s']:.1f} x one EXPLORE run alone "
              f"({result['baseline_single_explore_s']:.1f} s)")
    for key, what in (("cpu_s_jobs", "CPU of the jobs"),
                      ("cpu_s_compute", "... episodes, inverse, evaluation"),
                      ("compute_floor_s", f"... / {result['jobs']} cores: the floor (wall)"),
                      ("cpu_s_scheduler", "CPU of the Snakemake scheduler"),
                      ("noop_dry_run_s", "no-op snakemake -n (wall)"),
                      ("noop_dry_run_with_slurm_clients_s", "... with a silent scontrol on PATH")):
        if now.get(key) is None:
            continue
        extra = f"   {label}: {base[key]:.1f} s ({_ratio(now[key], base[key])})" if base and base.get(key) else ""
        print(f"{what:34s} {now[key]:8.1f} s{extra}")
    print(f"{'snakemake --version (wall)':34s} {result['snakemake_startup_s']:8.2f} s")
    print(f"SLURM executor plugin installed in this environment: {result['slurm_plugin_installed']} "
          "(environment-slurm.txt; a local install without it never asks scontrol)")
    print("\nper rule: jobs, summed job wall, summed CPU" + (f" [{label}]" if base else "")
          + "; CPU split: " + ", ".join(CATEGORIES))
    for rule, r in now["per_rule"].items():
        b = base["per_rule"].get(rule) if base else None
        old = f" [{b['cpu_s']:7.1f} s {_ratio(r['cpu_s'], b['cpu_s'])}]" if b else ""
        split = " ".join(f"{r['split_s'][k]:6.1f}" for k in CATEGORIES)
        print(f"  {rule:22s} {r['jobs']:4d} {r['job_seconds']:8.1f} s {r['cpu_s']:8.1f} s{old}  | {split}")
    for what, cpu in now["cpu_s_jobs_without_output_argument"].items():
        b = base["cpu_s_jobs_without_output_argument"].get(what) if base else None
        old = f" [{b:7.1f} s {_ratio(cpu, b)}]" if b else ""
        print(f"  {what:27s} {'':15s} {cpu:8.1f} s{old}   (a job that names no --out: its rule by what ran)")
    print_startup(now, base, label)
    claims = now["claims"]
    print("\nclaims:")
    for r in claims["rows"]:
        print(f"  {r['id']} {r['subject']} [{r['status'].upper()}]: {r['measured']}")
    if base:  # a baseline revision from before the claim rows has none: then they differ
        same = (_rows_as_of(claims["rows"], base["claims"].get("rows")) == base["claims"].get("rows")
                and base["claims"]["counts"] == claims["counts"])
        print(f"  same claim rows and counts as {label}: {same}")
        verdicts = [(r["id"], r["subject"], r["status"]) for r in claims["rows"]]
        base_verdicts = [(r["id"], r["subject"], r["status"]) for r in base["claims"].get("rows", [])]
        print(f"  same verdicts (which claims hold) as {label}: {verdicts == base_verdicts}")
    print("\nsalient / total per strategy (pooled over repetitions):")
    for name, per in claims["counts"].items():
        cells = ", ".join(f"{s} {v['salient']}/{v['total']} ({100 * v['rate']:.1f} %)" for s, v in per.items())
        print(f"  {name}: {cells}")


def _rows_as_of(rows, base_rows):
    """The claim rows without the fields a baseline's rows do not have yet and that are empty here
    (a `reason` is set only for a row that is not measurable): a new field alone is no change."""
    known = {k for r in base_rows or () for k in r}
    return [{k: v for k, v in r.items() if k in known or v is not None} for r in rows]


def print_startup(now: dict, base: dict | None, label: str):
    """The start-up table: CPU per job of start-up and of work, per kind of process."""
    print("\nstart-up: CPU per job of start-up (interpreter and imports) | of the work; start-up summed"
          + (f"   [{label}]" if base else ""))
    old = (base or {}).get("startup", {})
    for kind in list(now.get("startup", {})) + [k for k in old if k not in now.get("startup", {})]:
        cells = []
        for table in (now.get("startup", {}), old) if base else (now.get("startup", {}),):
            r = table.get(kind)
            per = r and r["jobs"] and (r["startup_s"] / r["jobs"], r["work_s"] / r["jobs"])
            cells.append(f"{r['jobs']:4d} x {per[0]:5.2f} | {per[1]:6.2f} s; {r['startup_s']:6.1f} s" if per
                         else (f"   (no job: {r['startup_s'] + r['work_s']:.1f} CPU-s)" if r else f"{'-':>33s}"))
        print(f"  {kind:22s} " + "   [".join(cells) + ("]" if base else ""))
    for tree, table in (("this tree", now.get("startup", {})), (label, old)):
        if table:
            total = sum(r["startup_s"] for r in table.values())
            print(f"  start-up of all job processes ({tree}): {total:.1f} CPU-s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="use config/tiny.yaml (quick check of this script)")
    ap.add_argument("--baseline-rev", metavar="REV", default=None,
                    help="also measure the tree of this git revision, first, as the baseline")
    ap.add_argument("--baseline-paths", nargs="+", metavar="PATH", default=(),
                    help="with --baseline-rev: the baseline is HEAD with only these paths as at REV")
    ap.add_argument("--configfile", nargs="+", type=Path, default=(), metavar="FILE",
                    help="extra config files for the measured run, not the baseline: with --baseline-rev "
                         "HEAD, a config choice beside the default")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="snakemake -j (default 2)")
    ap.add_argument("--workdir", type=Path, default=None, help="working folder (default under benchmarks/results)")
    args = ap.parse_args(argv)

    RESULTS.mkdir(parents=True, exist_ok=True)
    root = args.workdir or RESULTS / ("workflow_tiny" if args.tiny else "workflow_full")
    root.mkdir(parents=True, exist_ok=True)
    configs = ["config/tiny.yaml"] if args.tiny else []
    result = {"config": "tiny" if args.tiny else "default", "jobs": args.jobs, "cpu_count": os.cpu_count(),
              "load_average_1min_before": os.getloadavg()[0], "baseline_rev": args.baseline_rev,
              "baseline_paths": list(args.baseline_paths),
              "configfiles": [str(f) for f in args.configfile]}
    for f in args.configfile:
        if not f.is_file():
            sys.exit(f"--configfile {f}: no such file, expected a config file to merge over the default")
    if args.baseline_rev:
        with tempfile.TemporaryDirectory(prefix="reuse-baseline-") as tmp:
            tree = export_tree(args.baseline_rev, Path(tmp), args.baseline_paths)
            print(f"baseline: snakemake -j{args.jobs} all at {args.baseline_rev} ...", flush=True)
            result["baseline_run"] = measure(tree, root / "baseline", configs, args.jobs)
            print(f"  {result['baseline_run']['all_wall_s']:.1f} s", flush=True)
    else:
        n = 60 if args.tiny else 1000
        print(f"baseline: one {n}-step EXPLORE run of cube, alone ...", flush=True)
        result["baseline_single_explore_s"] = baseline_explore(root / "single", n)
        print(f"  {result['baseline_single_explore_s']:.1f} s", flush=True)
    print(f"snakemake -j{args.jobs} all ...", flush=True)
    result["current"] = measure(REPO, root / "current", configs + [str(f.resolve()) for f in args.configfile],
                                args.jobs)
    print(f"  {result['current']['all_wall_s']:.1f} s", flush=True)
    result["snakemake_startup_s"] = statistics.median(
        run([sys.executable, "-m", "snakemake", "--version"], root)[0] for _ in range(3))
    result["slurm_plugin_installed"] = importlib.util.find_spec("snakemake_executor_plugin_slurm") is not None
    result["load_average_1min_after"] = os.getloadavg()[0]
    out = RESULTS / f"workflow{'_tiny' if args.tiny else ''}.json"
    out.write_text(json.dumps(result, indent=1) + "\n")
    print_report(result)
    print(f"\nwritten {out}; outputs in {root}")


if __name__ == "__main__":
    main()

"""Hardware-path timings, each beside its baseline measured in the same run.

    python benchmarks/bench_hardware.py [--trajectories 2] [--replays 30]

timer    Baseline: the driver's 100 Hz slot scheduler for 10 s with no bus work (how late this
         machine wakes a sleeping loop: jitter and skipped slots no control loop can beat).
loop     The driver playing full 10 s DMP trajectories at 100 Hz against the byte-level
         emulator through dynamixel-sdk, with the emulator in a thread of this process and in a
         separate `reuse emulate-bus` process: achieved cycle rate, cycle work time (one sync
         write + six reads) p50/p99, period p50/p99, overruns, tracking error.
         Target: 100 Hz held with p99 < 10 ms.
replay   Hybrid replay of a captured 10 s path (FK of the measured joints resampled to the
         scene grid, then the pybullet scene with the virtual cube45), median over --replays,
         for each captured path that touches the object and one that does not, against the
         baseline of a full simulated episode of the same command. Target: <= 15 ms median.

Results: benchmarks/results/bench_hardware.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from reuse.robot import arm, dmp  # noqa: E402
from reuse.sim.environment import SimEnvironment  # noqa: E402
from reuse.hardware import capture as cap  # noqa: E402
from reuse.hardware.config import load_config  # noqa: E402
from reuse.hardware.driver import ArmDriver  # noqa: E402
from reuse.hardware.emulator import BusEmulator  # noqa: E402
from reuse.hardware.realtime import RealTimeSlots  # noqa: E402
from reuse.sim.scene import run_marker_path  # noqa: E402
from reuse.sim.task import resolve_task  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
BUDGET_MS = 10.0
REPLAY_TARGET_MS = 15.0


def pct(x, q):
    return float(np.percentile(np.asarray(x) * 1e3, q))


def timer_baseline(seconds=10.0, rate=100.0):
    """The driver's own slot scheduler (reuse.hardware.realtime.RealTimeSlots) with no bus work
    at all: what the machine allows any 100 Hz loop."""
    slots = RealTimeSlots(int(seconds * rate) + 1, rate)
    late, starts = [], []
    for k, start in slots:
        late.append(start - (slots.t0 + k * slots.period))
        starts.append(start)
    return {"achieved_rate_hz": float((slots.played - 1) / (starts[-1] - starts[0])), "cycles": slots.played,
            "skipped_samples": slots.skipped, "wakeup_late_p50_ms": pct(late, 50), "wakeup_late_p99_ms": pct(late, 99),
            "period_p50_ms": pct(np.diff(starts), 50), "period_p99_ms": pct(np.diff(starts), 99)}


def pick_commands(task, n_touch, rng):
    """Random motor-babbling commands: n_touch that touch the object in simulation, one that does not."""
    sim = SimEnvironment(task)
    b = dmp.motor_bounds()
    touch, miss = [], None
    while len(touch) < n_touch or miss is None:
        x = rng.uniform(b[:, 0], b[:, 1])
        _, q = dmp.joint_trajectories(x)
        if arm.truncate_self_collisions(q)[1].truncated:
            continue
        if sim.execute(x).effect[2]:
            touch.append(x)
        elif miss is None:
            miss = x
    return touch, miss


def play(port, commands, config):
    logs = []
    # Packet timeout widened to 250 ms as in the tests: on a shared machine the *emulator* can be
    # descheduled for longer than the SDK's 34 ms, which a real servo never is. Retries are counted.
    with ArmDriver(config, port=port, packet_timeout_ms=250.0) as driver:
        for x in commands:
            t, q = dmp.joint_trajectories(x)
            q, _ = arm.truncate_self_collisions(q)
            logs.append(driver.play(t, q))
    return logs


def loop_stats(logs):
    work = np.concatenate([g.cycle_work_s for g in logs])
    period = np.concatenate([np.diff(g.cycle_start_s) for g in logs])
    err = np.concatenate([np.abs(g.tracking_error_deg()).ravel() for g in logs])
    played = sum(len(g.time_s) for g in logs)
    elapsed = sum(g.cycle_start_s[-1] - g.cycle_start_s[0] for g in logs)
    return {"achieved_rate_hz": float((played - len(logs)) / elapsed), "cycles": int(played),
            "cycle_work_p50_ms": pct(work, 50), "cycle_work_p99_ms": pct(work, 99),
            "cycle_work_max_ms": float(work.max() * 1e3),
            "period_p50_ms": pct(period, 50), "period_p99_ms": pct(period, 99),
            "overruns": int(sum(g.overruns for g in logs)), "skipped_samples": int(sum(g.skipped for g in logs)),
            "retries": int(sum(g.retries for g in logs)),
            "tracking_rms_deg": float(np.sqrt((err ** 2).mean())), "tracking_p95_deg": float(np.percentile(err, 95)),
            "tracking_max_deg": float(err.max()),
            "work_p99_over_budget": pct(work, 99) / BUDGET_MS}


def loop_in_process(commands, config):
    with BusEmulator() as emu:
        return play(emu.port, commands, config)


def loop_separate_process(commands, config):
    proc = subprocess.Popen([sys.executable, "-m", "reuse", "emulate-bus"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        return play(proc.stdout.readline().strip(), commands, config)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def time_replay(log, task, repeats):
    """Captured path -> scene grid -> pybullet scene, median wall time."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        path = cap.fk_path(log, 10.0, 100.0)
        result = run_marker_path(path.time_s, path.marker_mm, task)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3), result


def time_sim(x, task, repeats):
    sim = SimEnvironment(task)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.execute(x)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trajectories", type=int, default=3,
                    help="contact trajectories (all but one in the thread setup, plus one without contact)")
    ap.add_argument("--replays", type=int, default=30)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args(argv)
    config = load_config()
    task = resolve_task("cube45")
    touch, miss = pick_commands(task, args.trajectories, np.random.default_rng(args.seed))
    out = {"machine_load_1min": float(open("/proc/loadavg").read().split()[0])}

    print("timer baseline (10 s) ...", flush=True)
    out["timer"] = timer_baseline()
    print(json.dumps(out["timer"]), flush=True)

    print("control loop, emulator thread in this process ...", flush=True)
    logs = loop_in_process(touch[:-1] + [miss], config)
    out["loop_emulator_thread"] = loop_stats(logs)
    print(json.dumps(out["loop_emulator_thread"]), flush=True)

    print("control loop, `reuse emulate-bus` in its own process ...", flush=True)
    logs_p = loop_separate_process(touch[-1:], config)
    out["loop_emulator_process"] = loop_stats(logs_p)
    print(json.dumps(out["loop_emulator_process"]), flush=True)

    for key in ("loop_emulator_thread", "loop_emulator_process"):
        stats = out[key]
        stats["rate_over_timer_rate"] = stats["achieved_rate_hz"] / out["timer"]["achieved_rate_hz"]
        stats["period_p99_over_timer_period_p99"] = stats["period_p99_ms"] / out["timer"]["period_p99_ms"]

    print("hybrid replay of captured 10 s paths ...", flush=True)
    captured = [(logs[i], touch[i]) for i in range(len(touch) - 1)] + [(logs_p[0], touch[-1])]
    paths = []
    for log, x in captured:
        ms, result = time_replay(log, task, args.replays)
        paths.append({"median_ms": ms, "physics_steps": int(result.physics_steps),
                      "effect": result.effect.tolist(),
                      "baseline_sim_episode_median_ms": time_sim(x, task, args.replays)})
    miss_ms, missed = time_replay(logs[-1], task, args.replays)
    medians = [p["median_ms"] for p in paths]
    out["replay"] = {
        "contact_paths": paths, "contact_median_of_medians_ms": float(np.median(medians)),
        "contact_worst_median_ms": float(max(medians)),
        "no_contact_path_median_ms": miss_ms, "no_contact_effect": missed.effect.tolist(),
        "baseline_sim_episode_no_contact_median_ms": time_sim(miss, task, args.replays),
        "target_ms": REPLAY_TARGET_MS,
    }
    r = out["replay"]
    r["contact_over_target"] = r["contact_median_of_medians_ms"] / REPLAY_TARGET_MS
    r["contact_over_sim_episode"] = r["contact_median_of_medians_ms"] / float(
        np.median([p["baseline_sim_episode_median_ms"] for p in paths]))
    print(json.dumps(r), flush=True)

    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_hardware.json").write_text(json.dumps(out, indent=1))
    loop = out["loop_emulator_process"]
    print(f"\nloop (separate emulator process): {loop['achieved_rate_hz']:.1f} Hz, work p50 "
          f"{loop['cycle_work_p50_ms']:.2f} ms / p99 {loop['cycle_work_p99_ms']:.2f} ms (budget {BUDGET_MS:g} ms), "
          f"{loop['overruns']} overruns; bare-timer baseline {out['timer']['achieved_rate_hz']:.1f} Hz, period p99 "
          f"{out['timer']['period_p99_ms']:.2f} ms")
    print(f"replay of captured 10 s contact paths: median {r['contact_median_of_medians_ms']:.2f} ms "
          f"(per path {', '.join(f'{m:.1f}' for m in medians)} ms; target {REPLAY_TARGET_MS:g} ms; "
          f"x{r['contact_over_sim_episode']:.2f} of a full sim episode); no contact {miss_ms:.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())

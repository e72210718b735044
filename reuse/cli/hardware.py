"""Hardware subcommands: `reuse emulate-bus` (the servo bus on a pty) and `reuse replay`."""

from __future__ import annotations

import signal
import sys

from ..errors import ReuseError
from .guards import guarded


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "emulate-bus", help="serve six emulated RX servos on a pseudo-terminal and print its path",
        description="Start a byte-level emulation of the arm's Dynamixel Protocol 1.0 bus (IDs and models "
                    "from the robot description) on a pseudo-terminal; print its device path, then serve "
                    "until Ctrl-C. Point `reuse explore --backend hardware --port PATH` at it.")
    p.add_argument("--hardware-config", default=None, help="hardware YAML for the baud rate and zero offsets "
                   "(default config/hardware.yaml); the IDs and models are reuse/robot/description.py's")
    p.add_argument("--link", default=None, help="also create this symlink to the device (e.g. /tmp/reuse-bus)")
    p.add_argument("--noise-ticks", type=float, default=0.0, help="uniform potentiometer noise on present "
                   "position reads, in ticks (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the position noise")
    p.add_argument("--fault", action="append", default=[], metavar="KIND:ID[xCOUNT][@AFTER][=TICKS]",
                   help="inject a fault: drop, corrupt, truncate, noise (replies), garble (the instruction), "
                        "overload, overheat, voltage (conditions), or forge=TICKS (a present position reading) on "
                        "servo ID, COUNT times, after AFTER packets addressed to it; repeatable")
    p.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    p.set_defaults(func=run_emulate_bus)

    r = subparsers.add_parser(
        "replay", help="re-simulate the recorded marker paths of a run in another task's scene",
        description="Replay every interaction's recorded marker path (a hardware run, or any run file "
                    "with marker path columns) in the scene of --task, e.g. a ball run on the cube "
                    "(the paper's Fig. 4). Writes a run file of kind 'replay' that the workflow reads "
                    "like any other run.")
    r.add_argument("--run", required=True, help="input run file (Parquet) with marker path columns")
    r.add_argument("--task", required=True, help="target task: a name in config/tasks.yaml or a JSON object")
    r.add_argument("--tasks-file", default=None, help="tasks YAML (default config/tasks.yaml)")
    r.add_argument("--out", required=True, help="output run file (Parquet)")
    r.add_argument("--no-prefilter", action="store_true", help="run full physics for every path")
    r.set_defaults(func=run_replay)


def run_emulate_bus(args) -> int:
    import time

    from ..hardware.config import load_config
    from ..hardware.emulator import BusEmulator, ServoBus, parse_fault
    from ..hardware import control_table as ct

    cfg = load_config(args.hardware_config)
    faults = [parse_fault(spec) for spec in args.fault]
    for f in faults:
        if f.servo_id not in cfg.ids:
            raise ReuseError(f"--fault {f.kind}:{f.servo_id}: no servo with ID {f.servo_id}, "
                             f"expected one of {cfg.ids}")
    centre = (ct.TICK_CENTRE + cfg.joint_map.zero_offsets_ticks).tolist()  # the arm rests at its zero pose
    bus = ServoBus.arm(cfg.ids, cfg.models, centre, noise_ticks=args.noise_ticks, seed=args.seed)
    for f in faults:
        bus.inject(f)
    emu = BusEmulator(bus, link=args.link).start()
    print(emu.port, flush=True)
    print(f"emulating servos {cfg.ids} (models {cfg.models}) at {cfg.baud_rate} baud on {emu.port}; "
          f"Ctrl-C to stop", file=sys.stderr, flush=True)
    def stop(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)  # `kill` stops it like Ctrl-C
    try:
        if args.duration is not None:
            time.sleep(args.duration)
        else:
            emu.wait()
    except KeyboardInterrupt:
        pass
    finally:
        emu.stop()
    return 0


@guarded("--run")
def run_replay(args) -> int:
    from ..hardware.replay import replay_run
    from ..sim.task import resolve_task

    task = resolve_task(args.task, args.tasks_file)
    summary = replay_run(args.run, task, args.out, prefilter=not args.no_prefilter)
    print(f"replayed {summary['rows']} marker paths of {args.run} on task '{task.name}': "
          f"{summary['salient']} salient -> {args.out}")
    return 0

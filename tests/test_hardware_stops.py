"""A stop signal at each point of a hardware interaction, on the emulated bus.

A child process runs one interaction of `run_to_file` on a HybridEnvironment and sends itself
SIGTERM (or SIGINT, then SIGKILL) at one known point, through a patched function; this process
then resumes the run. Whatever the point, the interaction is journalled as `ok` if the arm
played it in full (and `--resume` answers it from the journal without moving the arm), or as
`interrupted` if the motion was cut (and `--resume` plays it once more); never is a played
interaction lost or played twice, and no temp file is left in the journal folder."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from reuse.robot import dmp
from reuse.exploration.explore import ExplorationParams
from reuse.stages.runner import run_to_file
from reuse.hardware.config import load_config
from reuse.hardware.driver import ArmDriver
from reuse.hardware.emulator import BusEmulator
from reuse.hardware.hybrid import HybridEnvironment
from reuse.hardware.journal import PREFIX
from reuse.hardware.realtime import STOP_SIGNALS
from reuse.store.runfiles import read_run
from reuse.sim.task import resolve_task

ROOT = Path(__file__).resolve().parent.parent
FAST = dmp.DmpParams(real_time_per_tau_s=1.0)  # 2 s trajectories
PARAMS = ExplorationParams(n=1, k_boot=1)
SEED = 4


def hardware_env(port, journal, config_path) -> HybridEnvironment:
    """The environment of both processes: a 0.3 times smaller motor box keeps the 5 times
    faster trajectories within the servos' speed."""
    env = HybridEnvironment(resolve_task("cube45"), load_config(config_path), port=port, journal_dir=journal,
                            packet_timeout_ms=500.0, dmp_params=FAST)
    env.motor_bounds = env.motor_bounds.copy()
    env.motor_bounds[:-2] *= 0.3
    return env


CHILD = r"""
import os, signal, sys
import numpy as np
from dynamixel_sdk import PacketHandler
import reuse.hardware.hybrid as hybrid
import reuse.hardware.journal as hjournal
from reuse.stages.runner import run_to_file
from reuse.hardware.driver import ArmDriver
from reuse.store.journal import Journal
from tests.test_hardware_stops import PARAMS, SEED, hardware_env

port, journal, out, config, point = sys.argv[1:]


def stop(sig=signal.SIGTERM):
    os.kill(os.getpid(), sig)


def first_do(action, cls_or_module, name):  # cls_or_module.name runs action(*args) first
    real = getattr(cls_or_module, name)

    def patched(*a, **k):
        action(*a, **k)
        return real(*a, **k)
    setattr(cls_or_module, name, patched)


state = {"trajectory": False, "played": False, "sends": 0}
real_run = ArmDriver._run


def run(self, q, check_following=True):
    state["trajectory"] = check_following  # the trajectory itself, not the approach
    log = real_run(self, q, check_following)
    state["played"] = check_following
    return log


ArmDriver._run = run


def send(self, *a):
    if state["trajectory"]:
        state["sends"] += 1
        if state["sends"] == 60:
            stop(signal.SIGINT if point == "during-then-kill" else signal.SIGTERM)


if point == "before":
    first_do(lambda *a: stop(), hybrid._FkSource, "begin")
elif point in ("during", "during-then-kill"):
    first_do(send, ArmDriver, "_send")
elif point == "torque-off":  # the broadcast of the torque-off that ends the motion
    first_do(lambda self, port, dxl_id, *a: state["played"] and dxl_id == 254 and stop(),
             type(PacketHandler(1.0)), "write1ByteTxOnly")
elif point == "scene":
    first_do(lambda *a, **k: stop(), hybrid, "run_marker_path")
elif point == "record":
    first_do(lambda *a, **k: stop(), hjournal.np, "savez")
elif point == "after":
    first_do(lambda self, record: "step" in record and stop(), Journal, "write")
if point == "during-then-kill":  # the interrupted record's write is cut by SIGKILL
    first_do(lambda *a, **k: stop(signal.SIGKILL), hjournal.np, "savez")

env = hardware_env(port, journal, config)
try:
    run_to_file("explore", env, PARAMS, SEED, out, progress=False)
except KeyboardInterrupt as exc:
    env.close()
    print(f"stopped: {exc}", flush=True)
    sys.exit(128 + getattr(exc, "signum", signal.SIGINT))
env.close()
print("finished", flush=True)
"""


def _stop_signals_default():
    for sig in (signal.SIGINT, *STOP_SIGNALS):
        signal.signal(sig, signal.SIG_DFL)


def records(journal):
    out = []
    for f in sorted(journal.glob(f"{PREFIX}*.npz")):
        with np.load(f) as z:
            out.append((json.loads(str(z["record"])), z["effect"] if "effect" in z.files else None))
    return out


@pytest.fixture(scope="module")
def emulator():
    with BusEmulator() as emu:
        yield emu


def _configs(tmp_path):
    held = tmp_path / "hold.yaml"
    held.write_text("bus: {packet_timeout_ms: 500.0}\n")
    free = tmp_path / "free.yaml"
    free.write_text("bus: {packet_timeout_ms: 500.0}\ncontrol: {hold_between_interactions: false}\n")
    return held, free


def _stopped_then_resumed(emulator, tmp_path, monkeypatch, point):
    """Run the child to its stop at `point`, then resume here: (child, the statuses and the files
    it left in the journal folder, the trajectories played on resume)."""
    held, free = _configs(tmp_path)
    config = free if point == "torque-off" else held
    journal, out = tmp_path / "journal", tmp_path / "run.parquet"
    child = subprocess.run([sys.executable, "-c", CHILD, emulator.port, str(journal), str(out), str(config), point],
                           capture_output=True, text=True, timeout=120, cwd=ROOT, preexec_fn=_stop_signals_default,
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert not any(s["torque"] for s in emulator.snapshot())  # the arm is never left under torque
    assert not out.exists()
    first = [r["status"] for r, _ in records(journal)]
    left = sorted(p.name for p in journal.iterdir())
    plays = []
    real_play = ArmDriver.play
    monkeypatch.setattr(ArmDriver, "play", lambda self, *a: plays.append(1) or real_play(self, *a))
    with hardware_env(emulator.port, journal, config) as env:
        run_to_file("explore", env, PARAMS, SEED, out, resume=True, progress=False)
    final = records(journal)
    run = read_run(out)
    assert run.n == 1
    [(ok, effect)] = [(r, e) for r, e in final if r["status"] == "ok"]  # played in full exactly once
    np.testing.assert_array_equal(run.columns["effects"][0], effect)
    return child, (first, left), len(plays)


@pytest.mark.slow
@pytest.mark.parametrize("point", ["before", "during"])
def test_a_stop_before_or_during_the_motion_records_it_interrupted(emulator, tmp_path, monkeypatch, point):
    child, (first, _), plays = _stopped_then_resumed(emulator, tmp_path, monkeypatch, point)
    assert child.returncode == 128 + signal.SIGTERM, child.stderr
    assert child.stdout.strip() == "stopped: terminated by SIGTERM"
    assert first == ["interrupted"]
    assert plays == 1  # the cut interaction is played again, in full


@pytest.mark.slow
@pytest.mark.parametrize("point", ["torque-off", "scene", "record", "after"])
def test_a_stop_once_the_arm_has_played_keeps_the_record(emulator, tmp_path, monkeypatch, point):
    """After the motion (the driver's torque-off, the scene, the record's own write, the run
    journal's line) the stop waits for the `ok` record, and resuming does not move the arm."""
    child, (first, _), plays = _stopped_then_resumed(emulator, tmp_path, monkeypatch, point)
    assert child.returncode == 128 + signal.SIGTERM, child.stderr
    assert child.stdout.strip() == "stopped: terminated by SIGTERM"
    assert first == ["ok"]
    assert plays == 0


@pytest.mark.slow
def test_sigint_then_sigkill_leaves_no_temp_file(emulator, tmp_path, monkeypatch):
    """Ctrl-C mid-motion, then SIGKILL while the interrupted record is written: the record's temp
    file is left by the kill, and removed when the journal folder is next opened."""
    child, (first, left), plays = _stopped_then_resumed(emulator, tmp_path, monkeypatch, "during-then-kill")
    assert child.returncode == -signal.SIGKILL, child.stderr
    assert first == [] and plays == 1
    [temp] = left  # what the kill left: a hidden temp file of the record, and no record
    assert temp.startswith(f".{PREFIX}000000.npz.")
    assert sorted(p.name for p in (tmp_path / "journal").iterdir()) == [f"{PREFIX}000000.npz"]

"""The hybrid environment (arm on the emulated bus -> capture -> virtual object), its journal,
`reuse replay` and `reuse explore --backend hardware` end to end.

Most interactions use a 5x faster DMP (2 s trajectories) with commands scaled to keep joint
speeds in the servos' range; one CLI run plays a full 10 s trajectory."""

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from reuse.robot import arm, dmp
from reuse.sim.environment import SimEnvironment
from reuse.errors import RunFileError
from reuse.hardware import capture as cap
from reuse.hardware import control_table as ct
from reuse.hardware.config import load_config, validate
from reuse.hardware.driver import ServoError
from reuse.hardware.emulator import BusEmulator, Fault
from reuse.hardware.hybrid import HybridEnvironment, make_hybrid_environment
from reuse.hardware.journal import PREFIX
from reuse.hardware.motive import write_motive_csv
from reuse.hardware.realtime import STOP_SIGNALS
from reuse.hardware.natnet_client import FakeNatNetServer
from reuse.hardware.replay import replay_run
from reuse.store.runfiles import Step, make_metadata, read_run, read_steps, write_run
from reuse.sim.scene import run_marker_path
from reuse.sim.task import resolve_task

FAST = dmp.DmpParams(real_time_per_tau_s=1.0)
TIMEOUT_MS = 500.0


@pytest.fixture(scope="module")
def task():
    return resolve_task("cube45")


@pytest.fixture(scope="module")
def commands(task):
    """Scaled random commands, the first two touching the object in simulation."""
    rng = np.random.default_rng(11)
    b = dmp.motor_bounds()
    sim = SimEnvironment(task, dmp_params=FAST)
    touching, other = [], []
    while len(touching) < 2 or len(other) < 2:
        x = rng.uniform(b[:, 0], b[:, 1])
        x[:-2] *= 0.3
        (touching if sim.execute(x).effect[2] else other).append(x)
    return touching[:2] + other[:2]


@pytest.fixture
def emulator():
    with BusEmulator() as emu:
        yield emu


def env_for(task, emu, journal, config=None, **kw):
    return HybridEnvironment(task, config or load_config(), port=emu.port, journal_dir=journal,
                             packet_timeout_ms=TIMEOUT_MS, dmp_params=FAST, **kw)


def torques(emu):
    return [s["torque"] for s in emu.snapshot()]


def journal_records(journal):
    """The JSON record of every hardware interaction journalled in a folder, in order."""
    out = []
    for f in sorted(journal.glob(f"{PREFIX}*.npz")):
        with np.load(f) as z:
            out.append(json.loads(str(z["record"])))
    return out


def explore_command(port, tmp_path):
    """`reuse explore --backend hardware` on `port`: (argv, run file, its hardware journal folder)."""
    hw = tmp_path / "hardware.yaml"
    hw.write_text(f"bus: {{packet_timeout_ms: {TIMEOUT_MS}}}\n")  # widened for the test only
    out = tmp_path / "runs" / "explore.parquet"
    cmd = [sys.executable, "-m", "reuse", "explore", "--task", "cube45", "--seed", "4", "--n", "2", "--k-boot", "2",
           "--backend", "hardware", "--port", port, "--hardware-config", str(hw), "--out", str(out)]
    return cmd, out, out.with_name(out.name + ".hardware")  # where the explore CLI journals


def _stop_signals_default():
    """A child's stop signals as at a terminal: a suite started in the background inherits an
    ignored SIGINT (`cmd &` in a script) or SIGHUP (nohup), and the run would then ignore it too."""
    for sig in (signal.SIGINT, *STOP_SIGNALS):
        signal.signal(sig, signal.SIG_DFL)


def explore_on(emu, tmp_path):
    """The explore CLI in a subprocess on an emulator of this process, returned once the arm is
    under torque on its first trajectory: (process, journal folder)."""
    cmd, _, journal = explore_command(emu.port, tmp_path)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_stop_signals_default)
    deadline = time.monotonic() + 120
    while not all(torques(emu)):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else ""
        time.sleep(0.05)
    time.sleep(0.5)  # into the trajectory
    return proc, journal


def same_effect(a, b):
    """Bit-identical effects: the scene is deterministic and history independent."""
    np.testing.assert_array_equal(a, b)


def test_hybrid_interaction_end_to_end(task, commands, emulator, tmp_path):
    with env_for(task, emulator, tmp_path) as env:
        assert env.backend == "hardware" and env.records_marker_paths
        assert env.motor_bounds.shape == (26, 2) and env.sensory_bounds.tolist() == [[-150, 150], [-150, 150], [0, 1]]
        json.dumps(env.describe())
        outcomes = [env.execute(x) for x in commands[:3]]
    assert not any(torques(emulator))
    for x, o in zip(commands, outcomes):
        rec = o.recording  # always filled, even without record=True
        assert rec.time_s.shape == (201,) and rec.marker_mm.shape == rec.object_mm.shape == (201, 3)
        # The marker path is the forward kinematics of the measured joints, and the effect is
        # exactly what the scene makes of that path (hybrid replay is deterministic).
        np.testing.assert_allclose(rec.marker_mm, arm.forward_kinematics(rec.q_deg), atol=1e-9)
        same_effect(run_marker_path(rec.time_s, rec.marker_mm, task).effect, o.effect)
        # The played path stays close to the planned one (servo lag at ~100 deg/s).
        _, q_plan = dmp.joint_trajectories(x, FAST)
        assert np.abs(rec.q_deg - q_plan).mean() < 5.0
    files = sorted(tmp_path.glob(f"{PREFIX}*.npz"))
    assert len(files) == 3
    with np.load(files[0]) as z:
        record = json.loads(str(z["record"]))
        assert record["status"] == "ok" and record["capture"] == "fk"
        assert z["log_measured_deg"].shape[1] == 6 and z["planned_q_deg"].shape == (201, 6)
        np.testing.assert_array_equal(z["effect"], outcomes[0].effect)


def test_resumed_run_is_answered_from_the_journal_without_moving_the_arm(task, commands, emulator, tmp_path):
    with env_for(task, emulator, tmp_path) as env:
        first = env.execute(commands[0])
    packets = emulator.bus.packets
    with env_for(task, emulator, tmp_path) as env:
        opened = emulator.bus.packets
        again = env.execute(commands[0])
        assert env.replayed_from_journal == 1
        assert emulator.bus.packets == opened  # no trajectory played
    assert opened > packets
    np.testing.assert_array_equal(again.effect, first.effect)
    np.testing.assert_array_equal(again.recording.marker_mm, first.recording.marker_mm)
    # resume=False moves this task's entries to an archive folder and plays again.
    with env_for(task, emulator, tmp_path, resume=False) as env:
        env.execute(commands[0])
        assert env.replayed_from_journal == 0
    assert [f.name for f in tmp_path.glob(f"hardware_archive_*/{PREFIX}*.npz")] == [f"{PREFIX}000000.npz"]
    assert [f.name for f in tmp_path.glob(f"{PREFIX}*.npz")] == [f"{PREFIX}000001.npz"]


def test_a_fault_is_journalled_and_stops_the_arm(task, commands, emulator, tmp_path):
    with env_for(task, emulator, tmp_path) as env:
        env.execute(commands[2])
        emulator.inject(Fault("overload", 2, after=60))
        with pytest.raises(ServoError, match=r"servo 2 \(joint 2\) reported overload"):
            env.execute(commands[3])
        assert not any(torques(emulator))
    records = journal_records(tmp_path)
    assert [r["status"] for r in records] == ["ok", "fault"]
    assert "overload" in records[1]["error"]


def test_make_hybrid_environment_reads_the_config_file(task, emulator, tmp_path):
    hw = tmp_path / "hw.yaml"
    hw.write_text(f"bus: {{port: /dev/null-port, packet_timeout_ms: {TIMEOUT_MS}}}\n"
                  f"journal: {{directory: {tmp_path / 'journals'}}}\n")
    with make_hybrid_environment(task, hw, port=emulator.port) as env:  # --port wins over bus.port
        assert env.describe()["hardware"]["port"] == emulator.port
        assert env.journal.dir == tmp_path / "journals" / "cube45"
        snap = emulator.snapshot()
        assert [s["torque_limit"] for s in snap] == [512, 512, 512, 716, 512, 512]  # configured
    assert not any(torques(emulator))


def test_a_journal_folder_is_shared_by_tasks_without_mixing_them(task, commands, emulator, tmp_path):
    """The explore CLI journals beside its run file, so one folder may hold several tasks' runs:
    an interaction is only answered from the journal for the same command *and* task."""
    with env_for(task, emulator, tmp_path) as env:
        env.execute(commands[2])
    with env_for(resolve_task("ball45"), emulator, tmp_path) as env:
        env.execute(commands[2])
        assert env.replayed_from_journal == 0  # played again: another task's effect is not this one's
    with env_for(task, emulator, tmp_path) as env:
        env.execute(commands[2])
        assert env.replayed_from_journal == 1
    records = journal_records(tmp_path)
    assert [r["task"]["name"] for r in records] == ["cube45", "ball45"]
    assert [r["index"] for r in records] == [0, 1]


def test_motive_csv_capture_source(task, commands, emulator, tmp_path):
    """A Motive take per interaction: a 'camera' thread samples the emulated arm's true tip at
    ~120 Hz in a rotated mocap frame (metres, Y up) from before the move, with an occlusion, and
    exports the take when it ends, on Motive's exact 120 Hz frame times; the environment waits
    for the file, checks it, calibrates it, aligns it on the FK path and replays it."""
    m = np.eye(4)
    m[:3, :3] = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]  # mocap Y up -> base Z up
    m[:3, 3] = [50.0, 0.0, -20.0]
    raw = load_config().to_dict()
    raw["capture"].update(source="motive-csv", calibration={"matrix": m.tolist()})
    raw["capture"]["motive_csv"].update(directory=str(tmp_path / "motive"), wait_s=20.0)
    config = validate(raw)
    (tmp_path / "motive").mkdir()
    jm = config.joint_map

    def camera():
        t, p, start = [], [], time.perf_counter()
        while time.perf_counter() - start < 3.2:
            now = time.perf_counter() - start
            tip = arm.forward_kinematics(jm.to_deg(np.array([s.pos for s in emulator.bus.servos])))
            p.append((tip - m[:3, 3]) @ m[:3, :3])
            t.append(now)
            time.sleep(1 / 120.0)
        frames = np.arange(0.0, t[-1], 1 / 120.0)  # a Python thread's samples on Motive's frame clock
        p = cap.resample(np.array(t), np.array(p), frames)
        p[(frames > 1.2) & (frames < 1.25)] = np.nan
        write_motive_csv(tmp_path / "motive" / "interaction_00000.csv", frames, p / 1000.0, units="Meters")

    with env_for(task, emulator, tmp_path / "journal", config=config) as env:
        thread = threading.Thread(target=camera)
        thread.start()
        o = env.execute(commands[0])
        thread.join()
    with np.load(next((tmp_path / "journal").glob(f"{PREFIX}*.npz"))) as z:
        assert 0.15 < float(z["capture_offset_s"]) < 1.0  # the take began before the move
    gap = np.linalg.norm(o.recording.marker_mm - arm.forward_kinematics(o.recording.q_deg), axis=1)
    assert np.median(gap) < 3.0  # camera and joint reads see the same arm at other instants
    same_effect(run_marker_path(o.recording.time_s, o.recording.marker_mm, task).effect, o.effect)


def test_natnet_capture_source_follows_the_emulated_arm(task, commands, emulator, tmp_path):
    """A fake Motive that 'films' the emulated arm: the forward kinematics of the servos' true
    positions, in metres, streamed at 120 Hz over NatNet on 127.0.0.1."""
    jm = load_config().joint_map

    def camera(_t):
        ticks = [s.pos for s in emulator.bus.servos]  # read without the bus lock: a camera
        return tuple(arm.forward_kinematics(jm.to_deg(np.array(ticks))) / 1000.0)

    with FakeNatNetServer(camera) as server:
        raw = load_config().to_dict()
        raw["capture"]["source"] = "natnet"
        raw["capture"]["natnet"].update(command_port=server.command_port, data_port=server.command_port + 1)
        with env_for(task, emulator, tmp_path, config=validate(raw)) as env:
            o = env.execute(commands[1])
    fk = arm.forward_kinematics(o.recording.q_deg)  # measured joints, resampled to the same grid
    err = np.linalg.norm(o.recording.marker_mm - fk, axis=1)
    assert np.median(err) < 3.0  # both see the same arm; differences come from sampling instants
    same_effect(run_marker_path(o.recording.time_s, o.recording.marker_mm, task).effect, o.effect)


# -- reuse replay -------------------------------------------------------------------------

def hardware_like_run(path, task, commands):
    """A run file with marker path columns, as a hardware run writes it (here from sim)."""
    sim = SimEnvironment(task, dmp_params=FAST)
    steps = []
    for t, x in enumerate(commands):
        rec = sim.execute(x, record=True)
        steps.append(Step(t=t, strategy="motor", command=x, effect=rec.effect, truncated=rec.truncated,
                          marker={"time_s": rec.recording.time_s.tolist(), "x": rec.recording.marker_mm[:, 0].tolist(),
                                  "y": rec.recording.marker_mm[:, 1].tolist(), "z": rec.recording.marker_mm[:, 2].tolist()}))
    meta = make_metadata("run", "explore", task=task.to_dict(), params={"n": len(steps)}, seed=3, backend="hardware")
    write_run(steps, path, meta, motor_dim=26, marker_paths=True)
    return steps


def test_replay_a_run_on_another_task(task, commands, tmp_path):
    src, out = tmp_path / "ball.parquet", tmp_path / "ball_on_cube.parquet"
    ball = resolve_task("ball45")
    steps = hardware_like_run(src, ball, commands)
    summary = replay_run(src, task, out)
    run = read_run(out)
    assert run.meta["kind"] == "replay" and run.meta["backend"] == "hardware"
    assert run.meta["task"]["name"] == "cube45" and run.meta["params"]["source_task"] == "ball45"
    assert str(src) in run.meta["inputs"]
    replayed = read_steps(out)
    assert summary["rows"] == len(steps) == len(replayed)
    for s, r in zip(steps, replayed):
        np.testing.assert_array_equal(r.command, s.command)
        assert r.marker == s.marker and r.strategy == s.strategy
        m = np.column_stack([s.marker[k] for k in "xyz"])
        same_effect(r.effect, run_marker_path(np.array(s.marker["time_s"]), m, task).effect)
    # Replaying on the same task reproduces the recorded effects.
    same = tmp_path / "same.parquet"
    replay_run(src, ball, same)
    for a, b in zip(read_run(same).columns["effects"], read_run(src).columns["effects"]):
        same_effect(a, b)
    # The cube sits where the ball sat, so not every path touches both, but some must differ.
    assert not np.array_equal(read_run(out).columns["effects"], read_run(src).columns["effects"])


def test_replay_cli_and_its_errors(task, commands, tmp_path):
    from reuse.cli import main

    src, out = tmp_path / "run.parquet", tmp_path / "out.parquet"
    hardware_like_run(src, task, commands[:2])
    assert main(["replay", "--run", str(src), "--task", "ball45", "--out", str(out)]) == 0
    assert read_run(out).meta["task"]["name"] == "ball45"
    sim_run = tmp_path / "sim.parquet"
    meta = make_metadata("run", "explore", task=task.to_dict(), params={}, seed=1, backend="sim")
    write_run([Step(0, "motor", commands[0], np.zeros(3), False)], sim_run, meta, motor_dim=26)
    proc = subprocess.run([sys.executable, "-m", "reuse", "replay", "--run", str(sim_run), "--task", "cube45",
                           "--out", str(tmp_path / "x.parquet")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [f"error: {sim_run}: column 'marker_x' is missing; only runs with "
                                                f"marker path columns (hardware runs) can be replayed"]
    with pytest.raises(RunFileError):
        replay_run(tmp_path / "missing.parquet", task, out)


def bus_torques(port):
    """Torque enable of every servo, read over the bus with the stock SDK."""
    import dynamixel_sdk.port_handler as sdk_port
    from dynamixel_sdk import PacketHandler, PortHandler

    sdk_port.LATENCY_TIMER, old = 250, sdk_port.LATENCY_TIMER  # widened (tests only)
    try:
        p = PortHandler(port)
        p.openPort()
        ph = PacketHandler(1.0)
        values = [ph.read1ByteTxRx(p, i, ct.TORQUE_ENABLE)[0] for i in range(1, 7)]
        p.closePort()
        return values
    finally:
        sdk_port.LATENCY_TIMER = old


@pytest.mark.slow
def test_explore_cli_on_the_emulated_bus_interrupted_and_resumed(tmp_path):
    """`reuse emulate-bus` in one process, `reuse explore --backend hardware --port` in another.
    Ctrl-C after the first interaction: the torque goes off and nothing is lost; `--resume`
    finishes the run without playing the first interaction again (full 10 s trajectories)."""
    bus = subprocess.Popen([sys.executable, "-m", "reuse", "emulate-bus", "--duration", "200"],
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        port = bus.stdout.readline().strip()
        cmd, out, journal = explore_command(port, tmp_path)
        first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                 preexec_fn=_stop_signals_default)
        deadline = time.monotonic() + 120
        while not list(journal.glob(f"{PREFIX}*.npz")):
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(1.0)  # well into the second trajectory
        first.send_signal(signal.SIGINT)
        assert first.wait(timeout=60) == 130
        assert bus_torques(port) == [0] * 6
        assert not out.exists()
        start = time.monotonic()
        proc = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert 10.0 < time.monotonic() - start < 60.0  # one trajectory played, not two
    finally:
        bus.terminate()
        bus.wait(timeout=10)
    records = []
    for f in sorted(journal.glob(f"{PREFIX}*.npz")):
        with np.load(f) as z:
            records.append((json.loads(str(z["record"]))["status"], z["effect"] if "effect" in z.files else None))
    assert [r[0] for r in records] == ["ok", "interrupted", "ok"]
    run = read_run(out)
    assert run.meta["backend"] == "hardware" and run.n == 2
    np.testing.assert_array_equal(run.columns["effects"][0], records[0][1])
    np.testing.assert_array_equal(run.columns["effects"][1], records[2][1])
    step = read_steps(out)[0]
    assert len(step.marker["time_s"]) == 1001 and step.marker["time_s"][-1] == pytest.approx(10.0)
    assert run.meta["environment"]["hardware"]["port"] == port


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_stops_a_hardware_run_like_ctrl_c(emulator, tmp_path, sig):
    """SIGTERM (timeout, scancel, systemd) or SIGHUP mid-trajectory: torque off on every servo,
    the interaction journalled as interrupted, one line, and the shell's status 128 + signal."""
    proc, journal = explore_on(emulator, tmp_path)
    proc.send_signal(sig)
    assert proc.wait(timeout=60) == 128 + sig
    name = signal.Signals(sig).name
    assert proc.stderr.read().strip().splitlines() == [f"interrupted (terminated by {name})"]
    assert not any(torques(emulator))
    [record] = journal_records(journal)
    assert record["status"] == "interrupted" and record["error"] == f"terminated by {name}"


@pytest.mark.slow
def test_a_bus_that_disappears_mid_run_is_one_line(emulator, tmp_path):
    """The bus goes away mid-trajectory: the driver's one-line error (exit 2), no traceback, and
    the interaction journalled as a fault."""
    proc, journal = explore_on(emulator, tmp_path)
    port = emulator.port
    emulator.stop()
    assert proc.wait(timeout=60) == 2
    lines = proc.stderr.read().strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: serial port {port} failed ("), lines
    assert "the bus (or its emulator) is gone; torque not confirmed off on servos [1, 2, 3, 4, 5, 6]" in lines[0]
    [record] = journal_records(journal)
    assert record["status"] == "fault" and record["error"] == lines[0][len("error: "):]


@pytest.mark.slow
def test_an_instruction_garbled_twice_stops_a_hardware_run(emulator, tmp_path):
    """`--fault garble:3x2`: the retry is garbled too, so the run stops with the driver's one
    line (exit 2), the torque off and the interaction journalled as a fault."""
    proc, journal = explore_on(emulator, tmp_path)
    emulator.inject(Fault("garble", 3, count=2, after=20))
    assert proc.wait(timeout=60) == 2
    lines = proc.stderr.read().strip().splitlines()
    assert lines == ["error: servo 3 (joint 3): servo saw a corrupt instruction (checksum error bit) reading "
                     f"present position on {emulator.port}, after 1 retry; torque switched off on all servos"]
    assert not any(torques(emulator))
    [record] = journal_records(journal)
    assert record["status"] == "fault" and record["stats"]["servo_checksum"] == 2

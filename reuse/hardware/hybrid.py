"""The hybrid environment of the paper (section V-A): real arm, captured tip, virtual object.

execute(command): check it, DMP -> joint trajectories -> self-collision truncation -> play on
the arm at 100 Hz (soft limits clamped by the driver) while capturing the tip -> the captured
marker path, resampled to the scene grid, pushes the virtual object in the task's pybullet
scene -> effect. Every interaction is journalled before execute returns; a command already in
the journal (a resumed run) is answered from it without moving the arm.

Same attributes as reuse.sim.environment.SimEnvironment, with backend = "hardware" and
records_marker_paths = True: Outcome.recording is always filled (measured joints, captured
marker path and the object's path, on the scene grid).
"""

from __future__ import annotations

import time
import weakref
from pathlib import Path

import numpy as np

from . import capture as cap
from . import capture_bounds as bounds
from .config import HardwareConfig, load_config
from .driver import ArmDriver
from .journal import InteractionJournal
from .motive import check_frames, read_motive_csv
from ..robot import arm, dmp
from ..sim.environment import Outcome, Recording
from ..sim.scene import run_marker_path
from ..sim.task import Task


class _FkSource:
    name = "fk"

    def begin(self, index):
        pass

    def end(self, index, log, duration_s, rate_hz):
        return cap.fk_path(log, duration_s, rate_hz), {}

    def close(self):
        pass


class _NatNetSource:
    name = "natnet"

    def __init__(self, config: HardwareConfig):
        from .natnet_client import NatNetCapture

        c = config.capture
        self.calibration = cap.Calibration(config.calibration_matrix)
        self.max_gap = c["max_gap_s"]
        self.client = NatNetCapture.from_config(c["natnet"]).connect()

    def begin(self, index):
        self.client.start()

    def end(self, index, log, duration_s, rate_hz):
        t, p = self.client.stop()
        path, _ = bounds.mocap_path(t - log.start_perf_s, p, self.calibration, duration_s, rate_hz,
                                    self.max_gap, 0.0, cap.fk_path(log, duration_s, rate_hz), source="natnet")
        counts = {f"capture_{k}": v for k, v in self.client.counts.items()}  # refused, malformed, ...
        return path, {"capture_time_s": t - log.start_perf_s, "capture_mm": p, **counts}

    def close(self):
        self.client.close()


class _MotiveCsvSource:
    name = "motive-csv"

    def __init__(self, config: HardwareConfig):
        c = config.capture
        self.mc = c["motive_csv"]
        self.calibration = cap.Calibration(config.calibration_matrix)
        self.max_gap = c["max_gap_s"]

    def begin(self, index):
        pass

    def end(self, index, log, duration_s, rate_hz):
        path = Path(self.mc["directory"]) / self.mc["pattern"].format(index=index)
        deadline = time.monotonic() + self.mc["wait_s"]
        while not path.exists():
            if time.monotonic() > deadline:
                raise cap.CaptureError(f"{path}: Motive export of interaction {index} did not appear within "
                                       f"capture.motive_csv.wait_s = {self.mc['wait_s']:g} s")
            time.sleep(0.2)
        take = read_motive_csv(path, self.mc["marker"])
        check_frames(take, str(path), self.max_gap)
        reference = cap.fk_path(log, duration_s, rate_hz)
        marker, offset = bounds.mocap_path(take.time_s, take.position_mm, self.calibration, duration_s, rate_hz,
                                           self.max_gap, self.mc["time_offset_s"], reference, source=str(path))
        return marker, {"capture_time_s": take.time_s - offset, "capture_mm": take.position_mm,
                        "capture_offset_s": offset}

    def close(self):
        pass


def make_source(config: HardwareConfig):
    source = config.capture["source"]
    if source == "natnet":
        return _NatNetSource(config)
    if source == "motive-csv":
        return _MotiveCsvSource(config)
    return _FkSource()


class HybridEnvironment:
    backend = "hardware"
    records_marker_paths = True

    def __init__(self, task: Task, config: HardwareConfig, port: str | None = None, journal_dir=None,
                 prefilter: bool = True, packet_timeout_ms: float | None = None, resume: bool = True,
                 dmp_params: dmp.DmpParams = dmp.DEFAULT_DMP):
        self.task = task
        self.config = config.with_port(port)
        self.prefilter = prefilter
        self.dmp_params = dmp_params
        self.motor_bounds = dmp.motor_bounds()
        self.sensory_bounds = np.array(task.sensory_bounds, dtype=float)
        self.rate_hz = float(self.config.capture["scene_rate_hz"])
        if journal_dir is None:
            journal_dir = Path(self.config.journal_dir) / task.name
        self.journal = InteractionJournal(journal_dir, task.to_dict(), resume=resume)
        self.replayed_from_journal = 0
        self.driver = ArmDriver(self.config, packet_timeout_ms=packet_timeout_ms)
        self.source = None
        self.driver.open()
        try:
            self.source = make_source(self.config)
        except BaseException:
            self.driver.close()
            raise
        # Torque off when the environment is closed, collected or the interpreter exits.
        self._finalizer = weakref.finalize(self, _shutdown, self.driver, self.source)

    # -- the environment ----------------------------------------------------------------
    def execute(self, command, record: bool = False) -> Outcome:
        x = dmp.check_command(command, self.motor_bounds)
        stored = self.journal.lookup(x)
        if stored is not None:
            self.replayed_from_journal += 1
            return _outcome_from_journal(stored)
        with self.driver.signals.shielded():  # a stop once the arm has moved waits for the record
            return self._play(x)

    def _play(self, x) -> Outcome:
        """Play `x` on the arm and journal it; a stop signal cuts only the motion itself."""
        time_s, q = dmp.joint_trajectories(x, self.dmp_params)
        q, truncation = arm.truncate_self_collisions(q, rate_hz=self.dmp_params.rate_hz)
        index = len(self.journal)
        planned = {"planned_time_s": time_s, "planned_q_deg": q}
        trunc = {"truncated": truncation.truncated, "collision_index": truncation.collision_index,
                 "hold_index": truncation.hold_index}
        log = None
        try:
            with self.driver.signals.interruptible():  # the arm moving stops at once
                self.source.begin(index)
                log = self.driver.play(time_s, q)
            duration = float(time_s[-1] - time_s[0])
            path, raw = self.source.end(index, log, duration, self.rate_hz)
            result = run_marker_path(path.time_s, path.marker_mm, self.task, prefilter=self.prefilter, record=True)
        except BaseException as exc:  # Ctrl-C, SIGTERM (driver.Terminated) and SIGHUP are interruptions
            status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "fault"
            arrays = dict(planned, **(_log_arrays(log) if log is not None else {}))
            with self.driver.signals.shielded():  # a second signal must not cut the record short
                self.journal.write(x, status, arrays, error=str(exc) or type(exc).__name__,
                                   capture=self.source.name, stats=dict(self.driver.stats), **trunc)
            raise
        q_grid = cap.measured_joints_on(log, path.time_s)
        quat = getattr(result, "object_quat", None)
        recording = Recording(path.time_s, q_grid, path.marker_mm, result.object_mm, result.first_contact_time_s,
                              quat)
        arrays = dict(planned, **_log_arrays(log), **raw, marker_time_s=path.time_s, marker_mm=path.marker_mm,
                      q_deg=q_grid, object_mm=result.object_mm, object_quat=quat, effect=result.effect)
        trunc["truncated"] = bool(truncation.truncated or log.truncated)
        self.journal.write(x, "ok", arrays, capture=self.source.name, config_sha256=self.config.digest(),
                           first_contact_time_s=result.first_contact_time_s, summary=log.summary(), **trunc)
        truncated = bool(truncation.truncated or log.truncated)  # the driver re-checks after clamping
        return Outcome(np.asarray(result.effect, float), truncated, recording, truncation)

    def describe(self) -> dict:
        c = self.config
        return {"backend": self.backend, "task": self.task.to_dict(), "prefilter": self.prefilter,
                "hardware": {"port": c.port, "baud_rate": c.baud_rate, "ids": c.ids, "models": c.models,
                             "zero_offsets_ticks": c.servos["zero_offsets_ticks"],
                             "directions": c.servos["directions"],
                             "soft_limits_deg": c.servos["soft_limits_deg"],
                             "torque_limit_pct": c.servos["torque_limit_pct"], "control": c.control,
                             "capture": c.capture["source"], "scene_rate_hz": self.rate_hz,
                             "calibration": c.capture["calibration"]["matrix"],
                             "config_sha256": c.digest()},
                "journal": str(self.journal.dir)}

    def close(self) -> None:
        self._finalizer()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _shutdown(driver: ArmDriver, source) -> None:
    try:
        if source is not None:
            source.close()
    finally:
        driver.close()  # torque off on every servo


def _log_arrays(log) -> dict:
    return {f"log_{k}": v for k, v in log.arrays().items()}


def _outcome_from_journal(stored: dict) -> Outcome:
    rec = stored["record"]
    fc = rec.get("first_contact_time_s")
    recording = Recording(stored["marker_time_s"], stored["q_deg"], stored["marker_mm"], stored["object_mm"], fc,
                          stored.get("object_quat"))
    truncation = arm.Truncation(bool(rec["truncated"]), rec["collision_index"], rec["hold_index"])
    return Outcome(np.asarray(stored["effect"], float), truncation.truncated, recording, truncation)


def make_hybrid_environment(task: Task, config_path=None, port: str | None = None, journal_dir=None,
                            **kw) -> HybridEnvironment:
    """The hardware backend of `reuse explore/reuse --backend hardware` (docs/architecture.md).

    `config_path` None means config/hardware.yaml; `port` overrides bus.port; `journal_dir`
    None means <journal.directory>/<task name>. Keywords go to HybridEnvironment, e.g.
    resume=False to archive an existing journal instead of answering from it."""
    return HybridEnvironment(task, load_config(config_path), port=port, journal_dir=journal_dir, **kw)

"""Motive takes taken on trust: frames missing, a take at another rate than its header says,
ghost positions, wrong units, a take of another move, and malformed cells. Each stops the
interaction with one line; a good take still passes.

One trajectory is played once on the emulated bus (real dynamixel-sdk): its joint log is the
interaction every take here is checked against, through the Motive source of the hybrid
environment. (New names are imported inside the tests that use them.)"""

import json

import numpy as np
import pytest

from reuse.robot import arm, dmp
from reuse.hardware import capture as cap
from reuse.hardware.capture import CaptureError
from reuse.hardware.config import load_config, validate
from reuse.hardware.driver import ArmDriver
from reuse.hardware.emulator import BusEmulator
from reuse.hardware.hybrid import HybridEnvironment, _MotiveCsvSource
from reuse.hardware.journal import PREFIX
from reuse.hardware.motive import read_motive_csv, write_motive_csv
from reuse.sim.task import resolve_task

FAST = dmp.DmpParams(real_time_per_tau_s=1.0)  # 2 s trajectories
RATE = 100.0
OFFSET = 0.6  # the take starts this long before the move
M = np.eye(4)
M[:3, :3] = [[0, 0, 1], [1, 0, 0], [0, 1, 0]]  # mocap Y up -> base Z up
M[:3, 3] = [50.0, 0.0, -20.0]


def command(seed):
    rng = np.random.default_rng(seed)
    b = dmp.motor_bounds()
    x = rng.uniform(b[:, 0], b[:, 1])
    x[:-2] *= 0.3  # joint speeds within the servos' range at 5x
    return x


@pytest.fixture(scope="module")
def emulator():
    with BusEmulator() as emu:
        yield emu


@pytest.fixture(scope="module")
def played(emulator):
    """(joint log, duration) of one trajectory played on the emulated arm."""
    t, q = dmp.joint_trajectories(command(3), FAST)
    q, _ = arm.truncate_self_collisions(q, rate_hz=FAST.rate_hz)
    with ArmDriver(load_config(), port=emulator.port, packet_timeout_ms=500.0) as d:
        log = d.play(t, q)
    return log, float(t[-1] - t[0])


def config_for(folder, **capture):
    raw = load_config().to_dict()
    raw["capture"].update(source="motive-csv", calibration={"matrix": M.tolist()}, **capture)
    raw["capture"]["motive_csv"].update(directory=str(folder), wait_s=1.0)
    return validate(raw)


def take_of(base_mm_on_grid, duration, rate=120.0, extra_s=0.8):
    """What Motive exports of a tip path (robot base frame on the scene grid): frame times k / rate
    from OFFSET before the move, positions in the mocap frame (mm)."""
    t = np.arange(0.0, OFFSET + duration + extra_s, 1.0 / rate)
    grid = cap.scene_grid(duration, RATE)
    base = cap.resample(grid, base_mm_on_grid, t - OFFSET)
    m_inv = np.linalg.inv(M)
    return t, base @ m_inv[:3, :3].T + m_inv[:3, 3]


def capture(played, tmp_path, t, p_mm, **kw):
    """The Motive source of the hybrid environment on this take: (marker path, raw capture)."""
    log, duration = played
    write_motive_csv(tmp_path / "interaction_00000.csv", t, p_mm, units=kw.pop("units", "Millimeters"), **kw)
    return _MotiveCsvSource(config_for(tmp_path)).end(0, log, duration, RATE)


def fk(played):
    log, duration = played
    return cap.fk_path(log, duration, RATE).marker_mm


def test_a_good_take_passes_and_is_aligned(played, tmp_path):
    t, p = take_of(fk(played), played[1])
    p[(t > 1.0) & (t < 1.05)] = np.nan  # a short occlusion is interpolated
    path, raw = capture(played, tmp_path, t, p)
    assert raw["capture_offset_s"] == pytest.approx(OFFSET, abs=0.01)
    assert np.linalg.norm(path.marker_mm - fk(played), axis=1).max() < 2.0


def test_missing_frames_are_a_gap(played, tmp_path):
    """Frames absent for 1 s (no rows at all, not empty cells) used to be interpolated across."""
    t, p = take_of(fk(played), played[1])
    keep = (t < OFFSET + 0.5) | (t > OFFSET + 1.5)
    with pytest.raises(CaptureError, match=r"interaction_00000.csv: no frame for 1.0\d\d s after t = 1.09\d s "
                                           r"\(frames missing\), longer than capture.max_gap_s = 0.1 s$"):
        capture(played, tmp_path, t[keep], p[keep])


def test_a_take_at_another_rate_than_its_header(played, tmp_path):
    """A take exported at 1 Hz: refused whether its header says so or claims 120 Hz."""
    t, p = take_of(fk(played), played[1], rate=1.0, extra_s=2.0)
    with pytest.raises(CaptureError, match=r"metadata 'Export Frame Rate' is 1 Hz, frames 1 s apart, more than "
                                           r"capture.max_gap_s = 0.1 s$"):
        capture(played, tmp_path, t, p, frame_rate_hz=1.0)
    with pytest.raises(CaptureError, match=r"frames are 1.000000 s apart \(median\), expected 0.008333 s from the "
                                           r"metadata's 'Export Frame Rate' of 120 Hz$"):
        capture(played, tmp_path, t, p, frame_rate_hz=120.0)


def test_ghost_positions_are_beyond_the_arm_s_reach(played, tmp_path):
    from reuse.hardware.capture_bounds import REACH_MM

    assert REACH_MM == pytest.approx(25 + 56 + 83 + np.hypot(80, 68) + 67 + 78)
    t, p = take_of(fk(played), played[1])
    p[[40, 41, 200]] = 1e6
    with pytest.raises(CaptureError, match=r"the marker is 17320\d\d mm from the robot base at t = 0.333 s \(capture "
                                           r"time; 3 such frame\(s\)\), beyond the arm's reach of 414 mm \+ 25 mm"):
        capture(played, tmp_path, t, p)


def test_a_take_in_mm_labelled_meters(played, tmp_path):
    t, p = take_of(fk(played), played[1])
    with pytest.raises(CaptureError, match=r"the marker is \d{6} mm from the robot base .* wrong 'Length Units'"):
        capture(played, tmp_path, t, p, units="Meters")


def test_a_take_of_another_move_is_far_from_the_forward_kinematics(played, tmp_path):
    """Right rate, no gap, within reach, but the path of another command (another interaction's
    file): alignment finds its best offset, and the marker is still far from this arm's tip."""
    from reuse.hardware.capture_bounds import MAX_FK_DEVIATION_MM

    other = arm.forward_kinematics(dmp.joint_trajectories(command(4), FAST)[1])
    t, p = take_of(other, played[1])
    with pytest.raises(CaptureError, match=rf"the marker is \d+\.\d mm from the forward kinematics of the measured "
                                           rf"joints at t = \d\.\d\d s, more than the {MAX_FK_DEVIATION_MM:g} mm"):
        capture(played, tmp_path, t, p)


GOOD = """\
Format Version,1.23,Take Name,t,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,Length Units,Millimeters

,Type,Marker,Marker,Marker
,Name,Tip,Tip,Tip
,ID,1,1,1
,,Position,Position,Position
Frame,Time (Seconds),X,Y,Z
0,0.000000,1.0,2.0,3.0
1,0.008333,1.0,2.0,3.0
2,0.016667,1.0,2.0,3.0
"""


@pytest.mark.parametrize("old, new, message", [
    ("1,0.008333", "1,nan", r"line 9 column 'Time \(Seconds\)' is 'nan', expected a number of seconds$"),
    ("2,0.016667", "2,inf", r"line 10 column 'Time \(Seconds\)' is 'inf', expected a number of seconds$"),
    ("0.008333,1.0", "0.008333,NaN", r"line 9 column 3 \(Tip X\) is 'NaN', expected a number or an empty cell$"),
    ("Export Frame Rate,120.000000", "Export Frame Rate,fast",
     r"metadata 'Export Frame Rate' is 'fast', expected a positive number of frames per second$"),
    ("Export Frame Rate,120.000000", "Export Frame Rate,-120", r"metadata 'Export Frame Rate' is '-120'"),
])
def test_malformed_cells_are_one_line(tmp_path, old, new, message):
    path = tmp_path / "take.csv"
    path.write_text(GOOD.replace(old, new))
    with pytest.raises(CaptureError, match=r"take.csv: " + message):
        read_motive_csv(path)


def test_invalid_utf8_and_a_missing_frame_rate_are_one_line(tmp_path):
    from reuse.hardware.motive import check_frames

    path = tmp_path / "take.csv"
    path.write_bytes(GOOD.replace("Tip,Tip", "Tip,T\xefp").encode("latin-1"))
    with pytest.raises(CaptureError, match=r"take.csv: line 4 is not UTF-8 text \(byte 0xef\), expected a Motive "
                                           r"CSV export$"):
        read_motive_csv(path)
    path.write_text(GOOD.replace("Capture Frame Rate,120.000000,Export Frame Rate,120.000000,", ""))
    take = read_motive_csv(path)  # the reader takes it; a capture needs the rate to check frames against
    with pytest.raises(CaptureError, match=r"metadata has no 'Export Frame Rate' or 'Capture Frame Rate'"):
        check_frames(take, str(path), 0.1)


def test_a_bad_take_faults_the_interaction_and_stops_the_arm(emulator, played, tmp_path):
    """End to end: the hybrid environment plays, finds the ghost, journals a fault, torque off."""
    t, p = take_of(fk(played), played[1])
    p[100] = 1e6
    write_motive_csv(tmp_path / "interaction_00000.csv", t, p, units="Millimeters")
    env = HybridEnvironment(resolve_task("cube45"), config_for(tmp_path), port=emulator.port,
                            journal_dir=tmp_path / "journal", packet_timeout_ms=500.0, dmp_params=FAST)
    with env:
        with pytest.raises(CaptureError, match="beyond the arm's reach") as info:
            env.execute(command(3))
    assert "\n" not in str(info.value)
    assert not any(s["torque"] for s in emulator.snapshot())
    [record_file] = (tmp_path / "journal").glob(f"{PREFIX}*.npz")
    with np.load(record_file) as z:
        record = json.loads(str(z["record"]))
    assert record["status"] == "fault" and "beyond the arm's reach" in record["error"]

"""Capture sources: gap filling, calibration, time alignment, Motive CSV and a live NatNet
stream from a fake server on 127.0.0.1."""

import time

import numpy as np
import pytest

from reuse.robot import arm, dmp
from reuse.hardware import capture as cap
from reuse.hardware.capture import Calibration, CaptureError, MarkerPath
from reuse.hardware.motive import read_motive_csv, write_motive_csv
from reuse.hardware.natnet_client import FakeNatNetServer, NatNetCapture


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


# A mocap frame like Motive's (Y up), somewhere in the room: base = M @ mocap.
M = np.eye(4)
M[:3, :3] = rotation([1, 0, 0], np.pi / 2) @ rotation([0, 0, 1], 0.3)
M[:3, 3] = [120.0, -40.0, 900.0]
CAL = Calibration(M)
M_INV = np.linalg.inv(M)


@pytest.fixture(scope="module")
def reference():
    """A DMP tip path (10 s) in the base frame on the 100 Hz scene grid."""
    rng = np.random.default_rng(5)
    b = dmp.motor_bounds()
    t, q = dmp.joint_trajectories(rng.uniform(b[:, 0], b[:, 1]))
    return MarkerPath(t, arm.forward_kinematics(q), "fk")


def to_mocap(points_mm):
    return points_mm @ M_INV[:3, :3].T + M_INV[:3, 3]


def test_fill_gaps_interpolates_short_occlusions_and_rejects_long_ones():
    t = np.arange(20) / 100.0
    p = np.column_stack([t * 100, -t, np.ones_like(t)])
    holey = p.copy()
    holey[[0, 5, 6, 7, 19]] = np.nan
    np.testing.assert_allclose(cap.fill_gaps(t, holey, 0.05)[1:19], p[1:19])
    np.testing.assert_allclose(cap.fill_gaps(t, holey, 0.05)[[0, 19]], p[[1, 18]])  # ends held
    holey[5:12] = np.nan
    with pytest.raises(CaptureError, match=r"occluded for 0.080 s from t = 0.040 s, longer than "
                                           r"capture.max_gap_s = 0.05"):
        cap.fill_gaps(t, holey, 0.05)
    with pytest.raises(CaptureError, match="never visible"):
        cap.fill_gaps(t, np.full((20, 3), np.nan), 0.05)


def test_calibration_fit_recovers_the_transform(reference):
    fitted = Calibration.fit(to_mocap(reference.marker_mm), reference.marker_mm)
    np.testing.assert_allclose(fitted.matrix, M, atol=1e-6)
    np.testing.assert_allclose(CAL.apply(to_mocap(reference.marker_mm)), reference.marker_mm, atol=1e-9)


def mocap_take(reference, offset_s, rate=120.0, extra_s=1.5, occlude=(3.0, 3.06), noise=0.0, seed=0):
    """What a camera would record: the path at `rate` from before to after the trajectory."""
    t = np.arange(0.0, offset_s + reference.time_s[-1] + extra_s, 1.0 / rate)
    base = cap.resample(reference.time_s, reference.marker_mm, t - offset_s)
    p = to_mocap(base) + np.random.default_rng(seed).normal(0, noise, base.shape)
    p[(t - offset_s > occlude[0]) & (t - offset_s < occlude[1])] = np.nan
    return t, p


def test_mocap_path_calibrates_fills_aligns_and_resamples(reference):
    t, p = mocap_take(reference, offset_s=1.234, noise=0.2)
    path, offset = cap.mocap_path(t, p, CAL, 10.0, 100.0, 0.1, "auto", reference)
    assert offset == pytest.approx(1.234, abs=0.002)
    assert path.time_s.shape == (1001,) and path.time_s[-1] == pytest.approx(10.0)
    err = np.linalg.norm(path.marker_mm - reference.marker_mm, axis=1)
    assert err.max() < 2.0  # 0.2 mm camera noise, a 60 ms occlusion, 120 -> 100 Hz
    # A known offset gives the same answer without the search.
    fixed, used = cap.mocap_path(t, p, CAL, 10.0, 100.0, 0.1, 1.234)
    assert used == 1.234 and np.linalg.norm(fixed.marker_mm - reference.marker_mm, axis=1).max() < 2.0


def test_mocap_path_rejects_a_take_that_misses_the_trajectory(reference):
    t, p = mocap_take(reference, offset_s=0.5)
    with pytest.raises(CaptureError, match=r"frames cover .* of the trajectory's 0..10.000 s"):
        cap.mocap_path(t, p, CAL, 10.0, 100.0, 0.1, 5.0)


def test_motive_csv_round_trip_in_metres_with_occlusions(tmp_path, reference):
    t, p = mocap_take(reference, offset_s=0.8)
    path = tmp_path / "take.csv"
    write_motive_csv(path, t, p / 1000.0, name="StemTip", units="Meters")
    take = read_motive_csv(path)
    assert take.name == "StemTip" and take.kind == "Rigid Body" and take.frame_rate_hz == 120.0
    np.testing.assert_allclose(take.time_s, t, atol=1e-6)
    np.testing.assert_allclose(take.position_mm, p, atol=1e-3, equal_nan=True)
    path_mm, offset = cap.mocap_path(take.time_s, take.position_mm, CAL, 10.0, 100.0, 0.1, "auto", reference)
    assert offset == pytest.approx(0.8, abs=0.002)
    assert np.linalg.norm(path_mm.marker_mm - reference.marker_mm, axis=1).max() < 1.0


MOTIVE_EXPORT = """\
Format Version,1.23,Take Name,Take 2014-03-02 05.13.03 PM,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,Capture Start Time,2014-03-02 05.13.03.512 PM,Total Frames in Take,4,Total Exported Frames,4,Rotation Type,Quaternion,Length Units,Millimeters,Coordinate Space,Global

,Type,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Rigid Body,Marker,Marker,Marker
,Name,Base,Base,Base,Base,Base,Base,Base,Base,Tip,Tip,Tip
,ID,1,1,1,1,1,1,1,1,2,2,2
,,Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error,Position,Position,Position
Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,,X,Y,Z
0,0.000000,0,0,0,1,10.0,20.0,30.0,0.01,1.5,2.5,3.5
1,0.008333,0,0,0,1,10.0,20.0,30.0,0.01,,,
2,0.016667,0,0,0,1,10.0,20.0,30.0,0.01,1.7,2.7,3.7
3,0.025000,0,0,0,1,10.0,20.0,30.0,0.01,1.8,,3.8
"""


def test_motive_export_with_several_tracks_needs_a_name(tmp_path):
    path = tmp_path / "export.csv"
    path.write_text(MOTIVE_EXPORT)
    take = read_motive_csv(path, "Tip")
    assert take.kind == "Marker"
    np.testing.assert_allclose(take.position_mm[0], [1.5, 2.5, 3.5])
    assert np.isnan(take.position_mm[1]).all() and np.isnan(take.position_mm[3]).all()  # any axis blank
    np.testing.assert_allclose(read_motive_csv(path, "Base").position_mm[2], [10, 20, 30])
    # Without a name the one rigid body is taken; an unknown name lists what there is.
    assert read_motive_csv(path).name == "Base"
    with pytest.raises(CaptureError, match=r"no rigid body or marker named 'tip' .* has \['Base', 'Tip'\]"):
        read_motive_csv(path, "tip")


def test_motive_errors_name_file_line_and_column(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("Frame,Time\n0,0\n")
    with pytest.raises(CaptureError, match=r"bad.csv: line 1 does not start with 'Format Version'"):
        read_motive_csv(path)
    path.write_text(MOTIVE_EXPORT.replace("1.7,2.7,3.7", "1.7,oops,3.7"))
    with pytest.raises(CaptureError, match=r"bad.csv: line 10 column 12 \(Tip Y\) is 'oops', expected a number"):
        read_motive_csv(path, "Tip")
    path.write_text(MOTIVE_EXPORT.replace("Length Units,Millimeters", "Length Units,Inches"))
    with pytest.raises(CaptureError, match=r"'Length Units' is 'Inches'"):
        read_motive_csv(path, "Tip")


def test_natnet_client_records_a_live_stream_on_the_local_clock():
    """Synthetic frames at 120 Hz from a fake Motive on 127.0.0.1: positions in mm, untracked
    frames as NaN, frame times spaced by the stream's own timestamps."""
    def path(t):
        if 0.40 <= t < 0.45:
            return None  # occluded: the body is not tracked
        return (0.25 + 0.05 * t, -0.01, 0.30)

    with FakeNatNetServer(path) as server:
        with NatNetCapture(command_port=server.command_port, data_port=server.command_port + 1,
                           connect_timeout_s=5.0) as client:
            time.sleep(0.2)
            start = time.perf_counter()
            client.start()
            time.sleep(0.6)
            t, p = client.stop()
    assert len(t) >= 30
    np.testing.assert_allclose(np.diff(t), 1 / 120.0, atol=1e-6)
    assert start - 0.05 < t[0] < start + 0.05  # on perf_counter, within the stream's latency
    ok = np.isfinite(p).all(axis=1)
    assert 1 <= (~ok).sum() <= 8
    np.testing.assert_allclose(p[ok, 1:], np.tile([-10.0, 300.0], (ok.sum(), 1)), atol=1e-3)
    assert np.all(np.diff(p[ok, 0]) > 0)  # x grows 50 mm/s along the stream


def test_natnet_marker_id_and_connect_timeout():
    with FakeNatNetServer(lambda t: (0.1, 0.2, 0.3), marker_id=7) as server:
        with NatNetCapture(command_port=server.command_port, data_port=server.command_port + 1,
                           rigid_body_id=None, marker_id=7) as client:
            client.start()
            time.sleep(0.2)
            _, p = client.stop()
    assert len(p) > 5
    np.testing.assert_allclose(p, np.tile([100.0, 200.0, 300.0], (len(p), 1)), atol=1e-3)
    with FakeNatNetServer(lambda t: None) as silent:
        port = silent.command_port
    with pytest.raises(CaptureError, match=rf"no NatNet server answered at 127.0.0.1:{port} within 0.3 s"):
        NatNetCapture(command_port=port, data_port=port + 1, connect_timeout_s=0.3).connect()

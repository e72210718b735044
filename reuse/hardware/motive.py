"""OptiTrack Motive CSV exports: read one marker or rigid body position track.

Layout (Motive 1.x-3.x exports with the header enabled): a metadata line of key,value pairs
(`Format Version,1.23,...,Length Units,Millimeters,...`), a blank line, then label rows whose
label sits in the first or second cell (`Type`, `Name`, `ID`, optionally `Parent`), a row of
data kinds (`Rotation`, `Position`, `Mean Marker Error`, ...), the axis row starting with
`Frame,Time (Seconds)`, and one row per frame. Occluded values are empty cells. Exports
without a `Length Units` entry are in metres, Motive's default.

`check_frames` holds a take to what Motive writes: one row per frame at the header's frame
rate, so missing rows are a gap like occluded ones.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..files.safefile import read_bytes
from .capture import CaptureError

UNIT_TO_MM = {"meters": 1000.0, "centimeters": 10.0, "millimeters": 1.0}
TRACK_TYPES = ("Rigid Body", "Marker")
RATE_KEYS = ("Export Frame Rate", "Capture Frame Rate")  # the first present is the take's rate
# Motive's time column is frame number / export rate, printed to 1 us: the frames' spacing
# matches the header's rate far closer than this.
RATE_TOLERANCE = 0.01
# Far above one interaction's take (seconds of frames of a few bodies), so only a wrong file is refused.
TAKE_MAX_BYTES = 256 * 2**20


@dataclass
class MotiveTake:
    time_s: np.ndarray      # (N,) seconds from the take's first exported frame
    position_mm: np.ndarray  # (N, 3) mocap frame, NaN where occluded
    name: str
    kind: str               # 'Rigid Body' or 'Marker'
    frame_rate_hz: float | None
    metadata: dict


def _label(row: list[str]) -> str:
    for cell in row[:2]:
        if cell.strip():
            return cell.strip()
    return ""


def read_motive_csv(path, marker: str | None = None) -> MotiveTake:
    """Position track of `marker` (a Name in the export), or of its only rigid body / marker."""
    path = Path(path)
    data = read_bytes(path, TAKE_MAX_BYTES, "the Motive export", CaptureError)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise CaptureError(f"{path}: line {line} is not UTF-8 text (byte 0x{data[exc.start]:02x}), expected "
                           f"a Motive CSV export") from None
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise CaptureError(f"{path}: not a CSV file ({exc}), expected a Motive CSV export") from None
    if not rows or not rows[0] or rows[0][0].strip() != "Format Version":
        raise CaptureError(f"{path}: line 1 does not start with 'Format Version', expected a Motive CSV "
                           f"export with header information enabled")
    first = rows[0]
    meta = {first[i].strip(): first[i + 1].strip() for i in range(0, len(first) - 1, 2) if first[i].strip()}
    units = meta.get("Length Units", "Meters")
    scale = UNIT_TO_MM.get(units.lower())
    if scale is None:
        raise CaptureError(f"{path}: metadata 'Length Units' is {units!r}, expected one of Meters, "
                           f"Centimeters, Millimeters")
    try:
        axis_line = next(i for i, r in enumerate(rows) if r and r[0].strip() == "Frame")
    except StopIteration:
        raise CaptureError(f"{path}: no header row starting with 'Frame', expected "
                           f"'Frame,Time (Seconds),X,Y,Z,...'") from None
    labels = {}
    for r in rows[1:axis_line]:
        lab = _label(r)
        if lab in ("Type", "Name", "ID", "Parent"):
            labels[lab] = r
    if "Type" not in labels or "Name" not in labels:
        raise CaptureError(f"{path}: header rows 'Type' and 'Name' are missing above line {axis_line + 1}")
    kinds = rows[axis_line - 1]
    axes = [a.strip() for a in rows[axis_line]]
    if len(axes) < 2 or not axes[1].startswith("Time"):
        raise CaptureError(f"{path}: line {axis_line + 1} column 2 is {axes[1:2]}, expected 'Time (Seconds)'")

    def cell(r, c):
        return r[c].strip() if c < len(r) else ""

    tracks: dict[tuple[str, str], dict[str, int]] = {}
    for c, axis in enumerate(axes):
        if axis not in ("X", "Y", "Z") or cell(kinds, c) != "Position":
            continue
        typ, name = cell(labels["Type"], c), cell(labels["Name"], c)
        if typ in TRACK_TYPES:
            tracks.setdefault((typ, name), {})[axis] = c
    tracks = {k: v for k, v in tracks.items() if len(v) == 3}
    if marker is not None:
        chosen = [k for k in tracks if k[1] == marker]
        if not chosen:
            raise CaptureError(f"{path}: no rigid body or marker named {marker!r} (capture.motive_csv.marker); "
                               f"the export has {sorted(n for _, n in tracks) or 'none'}")
        chosen = sorted(chosen, key=lambda k: TRACK_TYPES.index(k[0]))[:1]
    else:
        bodies = [k for k in tracks if k[0] == "Rigid Body"]
        markers = [k for k in tracks if k[0] == "Marker"]
        chosen = bodies if len(bodies) == 1 else markers if (not bodies and len(markers) == 1) else []
        if not chosen:
            raise CaptureError(f"{path}: {len(tracks)} position tracks {sorted(n for _, n in tracks)}; set "
                               f"capture.motive_csv.marker to one of them")
    typ, name = chosen[0]
    cols = [tracks[chosen[0]][a] for a in ("X", "Y", "Z")]
    data = rows[axis_line + 1:]
    times, pos = np.empty(len(data)), np.full((len(data), 3), np.nan)
    n = 0
    for i, r in enumerate(data):
        if not any(x.strip() for x in r):
            continue
        line = axis_line + 2 + i
        times[n] = _finite(cell(r, 1))
        if math.isnan(times[n]):
            raise CaptureError(f"{path}: line {line} column 'Time (Seconds)' is "
                               f"{cell(r, 1)!r}, expected a number of seconds")
        for k, c in enumerate(cols):
            v = cell(r, c)
            if v:
                pos[n, k] = _finite(v) * scale
                if math.isnan(pos[n, k]):
                    raise CaptureError(f"{path}: line {line} column {c + 1} ({name} {'XYZ'[k]}) is {v!r}, "
                                       f"expected a number or an empty cell")
        n += 1
    times, pos = times[:n], pos[:n]
    pos[~np.isfinite(pos).all(axis=1)] = np.nan  # a frame with any axis missing is occluded
    if n and np.any(np.diff(times) <= 0):
        raise CaptureError(f"{path}: column 'Time (Seconds)' is not increasing")
    rate = None
    key = next((k for k in RATE_KEYS if meta.get(k)), None)
    if key is not None:
        rate = _finite(meta[key])
        if not rate > 0:
            raise CaptureError(f"{path}: metadata '{key}' is {meta[key]!r}, expected a positive number of "
                               f"frames per second")
    return MotiveTake(times, pos, name, typ, rate, meta)


def _finite(text: str) -> float:
    """The number in a cell, NaN unless it is a finite number."""
    try:
        value = float(text)
    except ValueError:
        return math.nan
    return value if math.isfinite(value) else math.nan


def check_frames(take: MotiveTake, source: str, max_gap_s: float) -> None:
    """A take is one row per frame at its header's rate: refuse one whose frames are spaced
    otherwise, or that misses frames for longer than `max_gap_s` (capture.max_gap_s)."""
    key = next((k for k in RATE_KEYS if take.metadata.get(k)), None)
    if take.frame_rate_hz is None:
        raise CaptureError(f"{source}: metadata has no {' or '.join(map(repr, RATE_KEYS))}, expected the take's "
                           f"frame rate in Motive's header")
    period = 1.0 / take.frame_rate_hz
    if period > max_gap_s:
        raise CaptureError(f"{source}: metadata '{key}' is {take.frame_rate_hz:g} Hz, frames {period:g} s apart, "
                           f"more than capture.max_gap_s = {max_gap_s:g} s")
    if len(take.time_s) < 2:
        raise CaptureError(f"{source}: {len(take.time_s)} frame(s), expected a take")
    spacing = np.diff(take.time_s)
    typical = float(np.median(spacing))
    if abs(typical - period) > RATE_TOLERANCE * period:
        raise CaptureError(f"{source}: frames are {typical:.6f} s apart (median), expected {period:.6f} s from "
                           f"the metadata's '{key}' of {take.frame_rate_hz:g} Hz")
    worst = int(np.argmax(spacing))
    if spacing[worst] > max_gap_s:
        raise CaptureError(f"{source}: no frame for {spacing[worst]:.3f} s after t = {take.time_s[worst]:.3f} s "
                           f"(frames missing), longer than capture.max_gap_s = {max_gap_s:g} s")


def write_motive_csv(path, time_s, position, name: str = "Tip", kind: str = "Rigid Body",
                     units: str = "Millimeters", frame_rate_hz: float = 120.0) -> None:
    """Write a track in Motive's export layout (for tests, demos and converted recordings).

    `position` is (N, 3) in `units`; NaN rows become empty cells (occlusions)."""
    position = np.asarray(position, float)
    header = [f"Format Version,1.23,Take Name,reuse,Capture Frame Rate,{frame_rate_hz:.6f},"
              f"Export Frame Rate,{frame_rate_hz:.6f},Total Exported Frames,{len(time_s)},"
              f"Rotation Type,Quaternion,Length Units,{units},Coordinate Space,Global", ""]
    if kind == "Rigid Body":
        header += [",Type," + ",".join([kind] * 8), ",Name," + ",".join([name] * 8),
                   ",ID," + ",".join(["1"] * 8),
                   ",," + ",".join(["Rotation"] * 4 + ["Position"] * 3 + ["Mean Marker Error"]),
                   "Frame,Time (Seconds),X,Y,Z,W,X,Y,Z,"]
    else:
        header += [",Type," + ",".join([kind] * 3), ",Name," + ",".join([name] * 3),
                   ",ID," + ",".join(["1"] * 3), ",," + ",".join(["Position"] * 3),
                   "Frame,Time (Seconds),X,Y,Z"]
    lines = list(header)
    for i, (t, p) in enumerate(zip(time_s, position)):
        xyz = ",".join(f"{v:.6f}" for v in p) if np.isfinite(p).all() else ",,"
        if kind == "Rigid Body":
            rot = "0.000000,0.000000,0.000000,1.000000" if np.isfinite(p).all() else ",,,"
            err = "0.000100" if np.isfinite(p).all() else ""
            lines.append(f"{i},{t:.6f},{rot},{xyz},{err}")
        else:
            lines.append(f"{i},{t:.6f},{xyz}")
    part = Path(f"{path}.part")  # then renamed: a reader waiting for `path` never sees half a take
    part.write_text("\n".join(lines) + "\n")
    part.replace(path)

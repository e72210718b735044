"""`reuse episode` and `reuse render` through the installed console script."""

import json
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest
from PIL import Image

from reuse.sim.environment import SimEnvironment
from reuse.store.trajectory import read_trajectory
from tests.conftest import folding_command, random_commands


def reuse(*args):
    return subprocess.run([sys.executable, "-m", "reuse", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def touching_command(tmp_path_factory, tasks):
    env = SimEnvironment(tasks["cube"])
    rng = np.random.default_rng(3)
    while True:
        x = random_commands(rng, 1)[0]
        if env.execute(x).effect[2]:
            path = tmp_path_factory.mktemp("cmd") / "touch.json"
            path.write_text(json.dumps(x.tolist()))
            return path, env.execute(x).effect


def test_episode_prints_effect_json(touching_command):
    path, effect = touching_command
    out = reuse("episode", "--task", "cube", "--command", str(path))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)  # stdout is exactly the JSON
    assert [data["dx"], data["dy"], data["saliency"]] == effect.tolist()
    full = json.loads(reuse("episode", "--task", "cube", "--command", str(path), "--no-prefilter").stdout)
    assert full == data


def test_episode_record_parquet(touching_command, tmp_path):
    path, effect = touching_command
    rec = tmp_path / "rec.parquet"
    assert reuse("episode", "--task", "cube", "--command", str(path), "--record", str(rec)).returncode == 0
    frame, meta = read_trajectory(rec)
    expected = (["time_s"] + [f"q{j}" for j in range(1, 7)]
                + [f"marker_{a}" for a in "xyz"] + [f"object_{a}" for a in "xyz"])
    assert list(frame.columns) == expected and len(frame) == 1001
    assert meta["task"]["name"] == "cube" and meta["backend"] == "sim"
    assert np.allclose(frame[["object_x", "object_y"]].iloc[-1] - frame[["object_x", "object_y"]].iloc[0],
                       effect[:2])
    assert pq.read_schema(rec).field("time_s").type == "double"


def test_truncation_is_recorded(tmp_path):
    path = tmp_path / "fold.json"
    path.write_text(json.dumps(folding_command().tolist()))
    out = reuse("episode", "--task", "cube", "--command", str(path), "--record", str(tmp_path / "r.parquet"))
    assert json.loads(out.stdout)["truncated"] is True
    assert read_trajectory(tmp_path / "r.parquet")[1]["truncated"] is True


@pytest.mark.parametrize("content, message", [
    ("[1, 2, 3]", "expected 26 values"),
    (json.dumps([0.0] * 24 + [None, 0.5]), "m24 is nan"),
    (json.dumps([999.0] + [0.0] * 23 + [0.5, 0.5]), "m00 = 999.0 is outside M"),
    ("{not json", "not valid JSON"),
])
def test_bad_command_file_exit_2_one_line(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    out = reuse("episode", "--task", "cube", "--command", str(path))
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert str(path) in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_unknown_task_exit_2(touching_command):
    out = reuse("episode", "--task", "pyramid", "--command", str(touching_command[0]))
    assert out.returncode == 2 and "unknown task 'pyramid'" in out.stderr and "Traceback" not in out.stderr


def test_missing_command_file_exit_2(tmp_path):
    out = reuse("episode", "--task", "cube", "--command", str(tmp_path / "nope.json"))
    assert out.returncode == 2 and "cannot read command file" in out.stderr


def test_render_writes_storyboard_and_gif(touching_command, tmp_path):
    out = reuse("render", "--task", "cube", "--command", str(touching_command[0]), "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    board = Image.open(tmp_path / "storyboard.png")
    assert board.size == (3 * 480, 2 * 360)
    pixels = np.asarray(board.convert("RGB")).astype(int)
    assert pixels.std() > 10  # a picture, not a blank sheet
    gif = Image.open(tmp_path / "episode.gif")
    assert gif.n_frames > 6

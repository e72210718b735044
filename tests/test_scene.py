"""The push scene: exact prefilter, determinism, replay, only the marker touches (docs/method.md section 4)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from reuse import errors
from reuse.sim import scene as scene_module
from reuse.sim.environment import SimEnvironment, marker_path
from reuse.sim.episode import MARKER_CHUNK, Episode, RestRule
from reuse.sim.scene import Scene, run_marker_path
from reuse.sim.task import Task, load_tasks, resolve_task
from tests.conftest import random_commands


@pytest.mark.slow
def test_prefilter_equals_full_physics(tasks):
    """>= 2000 random commands plus >= 200 that touch: effects with the prefilter and early stop
    equal full physics (every one of the 2400 physics steps) bit for bit."""
    rng = np.random.default_rng(7)
    fast = SimEnvironment(tasks["cube"], prefilter=True, early_stop=True)
    full = SimEnvironment(tasks["cube"], prefilter=False, early_stop=False)
    checked, touching = 0, 0
    while checked < 2000 or touching < 200:
        x = random_commands(rng, 1)[0]
        a = fast.execute(x).effect
        if checked >= 2000 and a[2] == 0:
            continue  # past the random block: search only for commands that touch
        b = full.execute(x).effect
        assert np.array_equal(a, b), (x.tolist(), a, b)
        checked += 1
        touching += int(a[2])
    assert touching >= 200


def test_untouched_effect_is_null_and_touched_moves(tasks, rng):
    env = SimEnvironment(tasks["cube"])
    effects = np.array([env.execute(x).effect for x in random_commands(rng, 400)])
    untouched = effects[effects[:, 2] == 0]
    assert np.all(untouched[:, :2] == 0.0)
    touched = effects[effects[:, 2] == 1]
    assert len(touched) > 0 and np.any(np.abs(touched[:, :2]) > 1.0)


def test_object_stays_in_the_arena(tasks, rng):
    """Walls and ceiling hold the object; the marker passes through them."""
    env = SimEnvironment(tasks["ball"])
    for x in random_commands(rng, 600):
        dx, dy, _ = env.execute(x).effect
        cx, cy = tasks["ball"].arena_centre_mm
        px, py = tasks["ball"].position_mm
        assert abs(px + dx - cx) <= 150 and abs(py + dy - cy) <= 150


def test_early_stop_alone_is_exact(tasks, rng):
    fast = SimEnvironment(tasks["ball"], prefilter=False, early_stop=True)
    full = SimEnvironment(tasks["ball"], prefilter=False, early_stop=False)
    for x in _touching(fast, rng, 10):
        assert np.array_equal(fast.execute(x).effect, full.execute(x).effect)


def _pass_then_push(scene, band_mm):
    """A marker path (time_s, mm) at table height: it passes the object at band_mm beyond the
    touching distance, leaves its reach, comes back and pushes straight through it."""
    x0, y0, z0 = scene.start_mm
    side = scene.touch_mm + band_mm
    legs = [np.linspace([x0 - 80, y0 + side, z0], [x0 + 80, y0 + side, z0], 300),  # the pass
            np.linspace([x0 + 80, y0 + side, z0], [x0 - 80, y0 + 80, z0], 200),  # out of reach
            np.linspace([x0 - 80, y0 + 80, z0], [x0 - 80, y0, z0], 100),
            np.linspace([x0 - 80, y0, z0], [x0 + 40, y0, z0], 300)]  # the push
    marker = np.concatenate(legs)
    return np.arange(len(marker)) * 0.01, marker


@pytest.mark.parametrize("name", ["cube", "ball"])
def test_early_stop_skips_a_pass_that_does_not_wake(tasks, name):
    """The early stop starts physics at the marker's last approach before the wake: a pass
    within reach that leaves again without waking the object is not simulated, and the effect,
    first contact and recording equal full physics."""
    scene = Scene(tasks[name])
    time_s, marker = _pass_then_push(scene, band_mm=15.0)
    fast = scene.run(time_s, marker, record=True)
    full = scene.run(time_s, marker, prefilter=False, early_stop=False, record=True)
    assert fast.touched and abs(fast.effect[0]) > 1.0
    assert np.array_equal(fast.effect, full.effect)
    assert fast.first_contact_time_s == full.first_contact_time_s
    assert np.array_equal(fast.object_mm, full.object_mm) and np.array_equal(fast.object_quat, full.object_quat)
    path = scene.physics_path(time_s, marker)
    in_reach = np.sum((path[1:] - scene.start_mm) ** 2, axis=1) < scene.reach_mm ** 2
    last_approach = int(np.flatnonzero(in_reach[:-1] < in_reach[1:])[-1]) + 1
    assert in_reach[:last_approach].sum() > 100  # the pass was within reach for many steps ...
    assert fast.physics_steps <= len(path) - 1 - last_approach  # ... and none of them ran


def test_next_approach_is_the_start_of_the_last_pass_before_the_wake(tasks):
    scene = Scene(tasks["cube"])
    time_s, marker = _pass_then_push(scene, band_mm=15.0)
    ep = Episode(scene, time_s, scene.physics_path(time_s, marker), record=False)
    d = np.sqrt(np.sum((ep.path[1:] - scene.start_mm) ** 2, axis=1))
    wake = int(np.flatnonzero(d ** 2 < ep.wake2)[0])
    start = ep.next_approach(0)
    assert d[start - 1] >= scene.reach_mm and np.all(d[start:wake] < scene.reach_mm)
    assert ep.next_approach(wake + 1) is None or ep.next_approach(wake + 1) > wake
    far = Episode(scene, time_s, scene.physics_path(time_s, marker + [0, 500, 0]), record=False)
    assert far.next_approach(0) is None


def test_rest_rule_needs_rest_time_of_slow_steps(tasks):
    physics = tasks["cube"].physics
    rule = RestRule(physics)
    slow = (0.5 * physics.rest_speed_mm_s * 1e-3, 0.0, 0.0), (0.0, 0.0, 0.5 * physics.rest_spin_rad_s)
    fast = (2.0 * physics.rest_speed_mm_s * 1e-3, 0.0, 0.0), (0.0, 0.0, 0.0)
    assert rule.steps == round(physics.rest_time_s / physics.time_step_s)
    assert not any(rule.at_rest(*slow) for _ in range(rule.steps - 1))
    assert not rule.at_rest(*fast)  # a fast step restarts the count
    assert not any(rule.at_rest(*slow) for _ in range(rule.steps - 1))
    rule.restart()  # as a step with the marker within reach does
    assert not any(rule.at_rest(*slow) for _ in range(rule.steps - 1))
    assert rule.at_rest(*slow)


def _touching(env, rng, n=5):
    found = []
    while len(found) < n:
        x = random_commands(rng, 1)[0]
        if env.execute(x).effect[2]:
            found.append(x)
    return found


def test_same_command_same_effect_in_any_order(tasks, rng):
    env = SimEnvironment(tasks["cube"])
    xs = _touching(env, rng)
    first = [env.execute(x).effect for x in xs]
    again = [env.execute(x).effect for x in reversed(xs)][::-1]
    fresh = Scene(tasks["cube"])  # a second world in the same process
    third = [fresh.run(*marker_path(x)[::2]).effect for x in xs]
    for a, b, c in zip(first, again, third):
        assert np.array_equal(a, b) and np.array_equal(a, c)


def test_bit_identical_across_processes(tasks, rng, tmp_path):
    env = SimEnvironment(tasks["ball"])
    xs = _touching(env, rng, 3)
    here = [env.execute(x).effect.tolist() for x in xs]
    script = ("import json,sys; import numpy as np; from reuse.sim.environment import SimEnvironment;"
              "from reuse.sim.task import load_tasks; env=SimEnvironment(load_tasks()['ball']);"
              "xs=json.load(open(sys.argv[1]));"
              "print(json.dumps([env.execute(np.array(x)).effect.tolist() for x in xs]))")
    path = tmp_path / "xs.json"
    path.write_text(json.dumps([x.tolist() for x in xs]))
    out = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True, check=True)
    there = json.loads(out.stdout.strip().splitlines()[-1])
    assert here == there  # exact float equality via JSON round trip of repr


def test_two_scenes_in_one_process_stay_apart(tasks, rng):
    """The contact loop passes the client id by position: two scenes (two pybullet clients) in
    one process give each the effects it gives alone."""
    commands = random_commands(rng, 80)
    alone = [SimEnvironment(tasks["ball"]).execute(x).effect for x in commands]
    cube, ball = Scene(tasks["cube"]), Scene(tasks["ball"])
    assert cube.client != ball.client
    touched = 0
    for x, ref in zip(commands, alone):
        time_s, _, path, _ = marker_path(x)
        cube.run(time_s, path)  # stepping the other client in between changes nothing
        got = ball.run(time_s, path).effect
        assert got.tobytes() == ref.tobytes()
        touched += int(got[2])
    assert touched > 0
    cube.close()
    ball.close()


@pytest.mark.parametrize("name", ["cube", "ball"])
def test_renderer_takes_no_part_in_the_physics(tasks, rng, monkeypatch, name):
    """Scenes drop pybullet's CPU renderer (episodes create bodies, and it meshes each one):
    the effects equal those of a scene that keeps it, bit for bit."""
    fast = Scene(tasks[name])
    monkeypatch.setattr(scene_module, "physics_client", lambda: scene_module.pb.connect(scene_module.pb.DIRECT))
    kept = Scene(tasks[name])
    load = scene_module.pb.loadPlugin  # the built-in renderer's id, or -1 once it is unloaded
    assert load("tinyRendererPlugin", physicsClientId=fast.client) < 0
    assert load("tinyRendererPlugin", physicsClientId=kept.client) >= 0
    assert _same_episodes(fast, kept, random_commands(rng, 200)) > 5


def _same_episodes(scene, reference, commands) -> int:
    """Run the commands through both scenes, episode after episode; assert the same effect bytes
    and physics steps; close both; return how many touched."""
    touched = 0
    for x in commands:
        time_s, _, path, _ = marker_path(x)
        got, ref = scene.run(time_s, path), reference.run(time_s, path)
        assert got.effect.tobytes() == ref.effect.tobytes() and got.physics_steps == ref.physics_steps
        touched += int(ref.effect[2])
    scene.close()
    reference.close()
    return touched


def _rebuild_both_fresh(scene):
    """The rebuild with a marker created anew as well, the reference for the one that re-adds it."""
    scene_module.pb.removeBody(scene.object, physicsClientId=scene.client)
    scene_module.pb.removeBody(scene.marker, physicsClientId=scene.client)
    scene._add_movers((scene.start_mm, scene.start_quat))


@pytest.mark.parametrize("name", ["cube", "ball"])
def test_a_marker_put_back_into_the_world_is_a_fresh_marker(tasks, rng, monkeypatch, name):
    """Episodes create the object anew but only re-add the marker to the world: episode after
    episode, the effects and physics steps equal those of a marker created for each, bit for bit."""
    kept = Scene(tasks[name])
    fresh = Scene(tasks[name])
    monkeypatch.setattr(fresh, "_rebuild", lambda: _rebuild_both_fresh(fresh))
    assert _same_episodes(kept, fresh, random_commands(rng, 300)) > 10


@pytest.mark.parametrize("name", ["cube", "ball"])
def test_marker_path_a_stretch_at_a_time_is_the_whole_path_at_once(tasks, rng, monkeypatch, name):
    """The contact loop converts the marker path to floats a stretch at a time: stretches of 1
    and 7 steps, the default, and the whole path at once give the same effects, first contacts,
    physics steps and recordings, bit for bit, with the early stop and in full physics."""
    scene = Scene(tasks[name])
    paths = [marker_path(x)[::2] for x in random_commands(rng, 120)]
    paths = [p for p in paths if scene.can_touch(*p)][:12]
    assert len(paths) >= 6

    def runs(chunk):
        monkeypatch.setattr(Episode, "chunk", chunk)
        out = []
        for early_stop in (True, False):
            for time_s, path in paths:
                r = scene.run(time_s, path, early_stop=early_stop, record=True)
                out.append((r.effect.tobytes(), r.first_contact_time_s, r.physics_steps,
                            r.object_mm.tobytes(), r.object_quat.tobytes()))
        return out

    whole = runs(10 ** 6)
    assert sum(e[1] is not None for e in whole) >= 4
    for chunk in (1, 7, MARKER_CHUNK):
        assert runs(chunk) == whole, chunk
    scene.close()


# (dx, dy, first contact time) of the first three touching commands of one random draw, as
# float.hex, taken from the scene as it was when they were recorded: a change to the scene's
# arithmetic shows here even where all its modes still agree with one another. A deliberate
# change of the physics (tasks.yaml) changes them: record the new values with the change.
RECORDED_EFFECTS = {
    "cube": [
        ("-0x1.5991b1170c7e0p+2", "0x1.06f213cacda09p+3", "0x1.2555555555555p+0"),
        ("0x1.a9292e2dd8f40p+3", "0x1.8e8418f839801p-2", "0x1.ddddddddddddep-2"),
        ("0x1.0d19850635000p-4", "0x1.6c21ca5de57dbp-3", "0x1.5dddddddddddep-2"),
    ],
    "ball": [
        ("-0x1.7320f11624400p+0", "0x1.2e57f498518d0p+1", "0x1.2dddddddddddep+0"),
        ("0x1.52b3f6400b560p+4", "0x1.3ee35b10d5fcdp+2", "0x1.e666666666666p-2"),
        ("-0x1.fec2b3c252580p+2", "0x1.1bce9be31cf3ep-3", "0x1.3555555555555p-1"),
    ],
}


@pytest.mark.parametrize("name", ["cube", "ball"])
def test_effects_are_the_recorded_ones_bit_for_bit(tasks, name):
    env = SimEnvironment(tasks[name])
    got = []
    for x in random_commands(np.random.default_rng(5), 400):
        r = env.execute(x, record=True)
        if r.effect[2]:
            got.append((r.effect[0].hex(), r.effect[1].hex(), float(r.recording.first_contact_time_s).hex()))
        if len(got) == 3:
            break
    assert got == [tuple(t) for t in RECORDED_EFFECTS[name]]


def test_replay_runs_the_same_scene_code(tasks, rng):
    env = SimEnvironment(tasks["cube"])
    x = _touching(env, rng, 1)[0]
    time_s, _, marker, _ = marker_path(x)
    assert np.array_equal(run_marker_path(time_s, marker, tasks["cube"]).effect, env.execute(x).effect)


def test_recording_has_every_sample(tasks, rng):
    env = SimEnvironment(tasks["cube"])
    x = _touching(env, rng, 1)[0]
    out = env.execute(x, record=True)
    frame = out.recording.to_frame()
    assert len(frame) == 1001
    assert list(frame.columns[:7]) == ["time_s", "q1", "q2", "q3", "q4", "q5", "q6"]
    final = frame[["object_x", "object_y"]].iloc[-1].to_numpy()
    start = frame[["object_x", "object_y"]].iloc[0].to_numpy()
    assert np.allclose(final - start, out.effect[:2])
    assert np.array_equal(env.execute(x).effect, out.effect)  # recording changes nothing


def test_cube2_is_four_widths_right(tasks):
    assert tasks["cube2"].position_mm == (245.0, -100.0)
    assert Scene(tasks["cube2"]).start_mm[1] == pytest.approx(-100.0, abs=0.1)  # settles within 0.1 mm


@pytest.mark.parametrize("name, size", [("cube45", 45.0), ("ball45", 45.0)])
def test_hardware_objects(tasks, name, size):
    scene = Scene(tasks[name])
    assert tasks[name].size_mm == size
    assert scene.start_mm[2] == pytest.approx(tasks[name].table_z_mm + size / 2, abs=0.1)


@pytest.mark.parametrize("change, message", [
    ({"shape": "pyramid"}, "'shape'"),
    ({"size_mm": -3}, "'size_mm'"),
    ({"position_mm": [1]}, "'position_mm'"),
    ({"physics": {"friction": 1}}, "unknown key 'friction'"),
    ({"colour": "red"}, "unknown key 'colour'"),
])
def test_bad_task_definitions_are_named(tasks, change, message):
    data = {**tasks["cube"].to_dict(), **change}
    with pytest.raises(errors.ConfigError, match=message):
        Task.from_dict(data, source="test")


def test_task_json_round_trip(tasks):
    assert resolve_task(tasks["ball"].to_json()) == tasks["ball"]
    with pytest.raises(errors.ConfigError, match="unknown task 'bal'"):
        resolve_task("bal")


def test_tasks_file_errors_name_the_file(tmp_path):
    bad = tmp_path / "tasks.yaml"
    bad.write_text("tasks:\n  cube: {shape: cube, size_mm: 25, position_mm: [245, 0], mass_kg: 'x'}\n")
    with pytest.raises(errors.ConfigError, match=r"tasks.yaml.*'mass_kg'"):
        load_tasks(bad)

"""One episode of the interaction scene (reuse/sim/scene.py): what the contact loop knows of the
marker path and the object, the rest rule that puts the object to sleep, and the early stop
(the next step from which physics must run)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MM = 1e-3
WAKE_MARGIN_MM = 2.0
MARKER_CHUNK = 128  # steps of marker path converted to floats at a time (Episode.marker_lists)


@dataclass
class SceneResult:
    effect: np.ndarray  # (dx, dy, saliency), mm
    touched: bool
    first_contact_time_s: float | None
    physics_steps: int  # steps actually simulated
    object_mm: np.ndarray | None = None  # (T, 3) at the input sample times, when recorded
    object_quat: np.ndarray | None = None  # (T, 4) xyzw, when recorded (for rendering)


class RestRule:
    """The rest rule (part of the scene model): an awake object slower than rest_speed_mm_s and
    rest_spin_rad_s for rest_time_s, with the marker out of reach all that time, is put to sleep."""

    def __init__(self, physics):
        self.speed2 = (physics.rest_speed_mm_s * MM) ** 2
        self.spin2 = physics.rest_spin_rad_s ** 2
        self.steps = max(1, int(round(physics.rest_time_s / physics.time_step_s)))
        self.still = 0

    def restart(self):
        self.still = 0

    def at_rest(self, velocity, spin) -> bool:
        """One step's linear velocity (m/s) and spin (rad/s), the marker out of reach: is the
        object at rest now? (A step with the marker within reach restarts the count.)"""
        v, w = velocity, spin
        if v[0] ** 2 + v[1] ** 2 + v[2] ** 2 < self.speed2 and w[0] ** 2 + w[1] ** 2 + w[2] ** 2 < self.spin2:
            self.still += 1
        else:
            self.still = 0
        return self.still >= self.steps


class Episode:
    """What one episode knows: the marker path at the physics rate, the object's pose and
    state (resting or awake), the first touch, and the per-step recording when asked."""

    chunk = MARKER_CHUNK

    def __init__(self, scene, time_s: np.ndarray, path: np.ndarray, record: bool,
                 start_dist2: np.ndarray | None = None):
        self.scene = scene
        self.time_s, self.path = time_s, path
        self.n_steps = n = path.shape[0] - 1
        self.dt = dt = scene.task.physics.time_step_s
        steps = np.diff(path, axis=0)
        # Wake only when a touch is possible within one step: a woken, untouched object would
        # otherwise pick up solver drift.
        step_mm = np.sqrt(np.sum(steps ** 2, axis=1))
        self.wake2 = (scene.touch_mm + step_mm.max(initial=0.0) + WAKE_MARGIN_MM) ** 2
        self._steps = steps
        self.rest_rule = RestRule(scene.task.physics)
        self.object_mm = tuple(scene.start_mm.tolist())
        self.quat = scene.start_quat
        self.resting, self.parked = True, True  # asleep at the start pose; marker parked
        self.touched, self.first_contact, self.stepped = False, None, 0
        self._near = self._wakeable = None
        if start_dist2 is not None:  # the path's squared distances to the start pose, as run() had them
            self._distances(start_dist2)
        self.record = record
        self.trace = np.empty((n + 1, 3)) if record else None
        self.quats = np.empty((n + 1, 4)) if record else None
        self.kept = 0  # recording filled up to this index
        if record:
            self.trace[0], self.quats[0] = scene.start_mm, scene.start_quat

    def next_approach(self, i: int) -> int | None:
        """The early stop: the step >= i from which the object must be simulated (None: never
        again). That is the start of the marker's last approach within reach before the next
        step at which it can wake the resting object. Every step before it changes nothing:
        the object sleeps, the marker was parked when the object fell asleep, and a pass within
        reach that ends out of reach without waking the object leaves no trace (tested against
        full physics)."""
        if self._near is None:
            self._distances(self.scene._dist2(self.path[1:], self.object_mm))
        later = np.flatnonzero(self._wakeable[i:])
        if later.size == 0:
            return None
        wake = i + int(later[0])
        away = np.flatnonzero(~self._near[i:wake])
        start = i + int(away[-1]) + 1 if away.size else i
        self.keep(start)
        return start

    def _distances(self, d2: np.ndarray) -> None:
        """Where along the path the marker is within reach of, and can wake, the resting object."""
        self._near, self._wakeable = d2 < self.scene.reach_mm ** 2, d2 < self.wake2

    def marker_lists(self, first: int) -> tuple[list, list, list]:
        """(targets m, velocities m/s, positions mm) of steps first .. first + self.chunk - 1
        as flat lists. Plain Python floats in the loop: numpy scalar arithmetic costs more than
        the physics. A stretch at a time: a contact phase simulates a few hundred of a path's
        2400 steps, and converting the whole rest of the path cost more than the stepping."""
        stop = first + self.chunk
        ahead = self.path[1 + first:1 + stop]
        velocity = self._steps[first:stop] * (MM / self.dt)
        return (ahead * MM).ravel().tolist(), velocity.ravel().tolist(), ahead.ravel().tolist()

    def fall_asleep(self):
        self.resting = True
        self._near = None  # the object rests somewhere else now

    def touch(self, i: int):
        self.touched, self.first_contact = True, (i + 1) * self.dt + self.time_s[0]

    def keep(self, i: int):
        """Record the object's pose at every sample index up to i."""
        if self.record and i > self.kept:
            self.trace[self.kept + 1:i + 1], self.quats[self.kept + 1:i + 1] = self.object_mm, self.quat
            self.kept = i

    def result(self) -> SceneResult:
        scene = self.scene
        start = scene.start_mm
        self.keep(self.n_steps)
        if not self.touched:  # an untouched object has not moved: no solver drift counts as an effect
            obj = start.copy()
            if self.record:
                self.trace[:], self.quats[:] = obj, scene.start_quat
        else:
            obj = np.array(self.object_mm)
        effect = np.array([obj[0] - start[0], obj[1] - start[1], float(self.touched)])
        if not self.record:
            return SceneResult(effect, self.touched, self.first_contact, self.stepped)
        idx = np.minimum(np.round((self.time_s - self.time_s[0]) / self.dt).astype(int), self.n_steps)
        return SceneResult(effect, self.touched, self.first_contact, self.stepped, self.trace[idx], self.quats[idx])

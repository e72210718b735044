"""The interaction scene (docs/method.md section 4): pybullet DIRECT, only the marker touches the object.

SI units inside pybullet, mm at the interface. The object sleeps at rest (a sleeping rigid body
is not integrated): at the start, and again once it has been slower than physics.rest_speed_mm_s
for physics.rest_time_s with the marker out of reach (the rest rule, part of the scene model in
every mode).
The marker wakes it when it comes within touching range. An object that is never touched has
not moved, so its effect is exactly the null effect: the prefilter, which skips physics when the
marker never comes within reach, is exact; so is the early stop, which skips the steps where the
object sleeps and the marker is out of reach. Each episode rebuilds the world from scratch:
restoreState leaves Bullet's contact caches behind, and effects then depended on the episode
before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ._bullet import pb, physics_client

from .task import Task

MM = 1e-3
# Collision groups: the object collides with the marker and the static arena; nothing else.
OBJECT_GROUP, MARKER_GROUP, STATIC_GROUP = 0b001, 0b010, 0b100
# Beyond pybullet's contact breaking threshold (20 mm) and AABB margins: no manifold can exist.
REACH_MARGIN_MM = 30.0
WALL_THICKNESS_MM = 20.0
WAKE_MARGIN_MM = 2.0
SETTLE_TIME_S = 1.0
PARKED_MM = (0.0, 0.0, -10000.0)  # far below the table, out of every body's reach
PARKED = tuple(v * MM for v in PARKED_MM)
NULL_EFFECT = np.zeros(3)


@dataclass
class SceneResult:
    effect: np.ndarray  # (dx, dy, saliency), mm
    touched: bool
    first_contact_time_s: float | None
    physics_steps: int  # steps actually simulated
    object_mm: np.ndarray | None = None  # (T, 3) at the input sample times, when recorded
    object_quat: np.ndarray | None = None  # (T, 4) xyzw, when recorded (for rendering)


def object_bounding_radius_mm(task: Task) -> float:
    half = task.size_mm / 2.0
    return half * np.sqrt(3.0) if task.shape == "cube" else half


class Scene:
    """One pybullet world for one task; `run` replays a marker path from the same start state."""

    def __init__(self, task: Task):
        self.task = task
        self.client = physics_client()
        self._build()
        # Settle on the table once; every episode then starts from this pose, asleep.
        for _ in range(int(round(SETTLE_TIME_S / task.physics.time_step_s))):
            pb.stepSimulation(physicsClientId=self.client)
        self.start_mm, self.start_quat = self._object_pose()
        self.touch_mm = task.marker_diameter_mm / 2.0 + object_bounding_radius_mm(task)
        self.reach_mm = self.touch_mm + REACH_MARGIN_MM

    def close(self):
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None

    def __del__(self):  # pragma: no cover - interpreter shutdown order varies
        try:
            self.close()
        except Exception:
            pass

    # -- construction -------------------------------------------------------------------
    def _body(self, shape, mass, pos_mm, group, mask):
        # Maximal coordinates: a plain rigid body, whose forced sleep Bullet keeps until woken.
        body = pb.createMultiBody(mass, shape, basePosition=[v * MM for v in pos_mm],
                                  useMaximalCoordinates=True, physicsClientId=self.client)
        pb.setCollisionFilterGroupMask(body, -1, group, mask, physicsClientId=self.client)
        return body

    def _build(self):
        """The static world (table, walls, ceiling), then the object and the marker."""
        t, c = self.task, self.client
        ph = t.physics
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setPhysicsEngineParameter(fixedTimeStep=ph.time_step_s, numSolverIterations=ph.solver_iterations,
                                     deterministicOverlappingPairs=1, physicsClientId=c)
        plane = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
        self._body(plane, 0, (0, 0, t.table_z_mm), STATIC_GROUP, OBJECT_GROUP)
        cx, cy = t.arena_centre_mm
        half, wall = t.arena_mm / 2.0, WALL_THICKNESS_MM / 2.0
        zc = t.table_z_mm + half
        for axis in (0, 1):
            for side in (-1, 1):
                ext = [half + 2 * wall, half + 2 * wall, half]
                ext[axis] = wall
                pos = [cx, cy, zc]
                pos[axis] += side * (half + wall)
                box = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[e * MM for e in ext], physicsClientId=c)
                self._body(box, 0, pos, STATIC_GROUP, OBJECT_GROUP)
        ceiling = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[(half + 2 * wall) * MM] * 2 + [wall * MM],
                                          physicsClientId=c)
        self._body(ceiling, 0, (cx, cy, t.table_z_mm + t.arena_mm + wall), STATIC_GROUP, OBJECT_GROUP)

        h = t.size_mm / 2.0
        if t.shape == "cube":
            self._object_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[h * MM] * 3, physicsClientId=c)
        else:
            self._object_shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=h * MM, physicsClientId=c)
        self._marker_shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=t.marker_diameter_mm / 2.0 * MM,
                                                     physicsClientId=c)
        self._add_movers()

    def _add_movers(self, start=None):
        """Create the object (at `start` = (position mm, quaternion), asleep; or at its nominal
        pose, awake, to settle) and the marker. Episodes re-create both, because bodies that
        lived through an episode keep Bullet contact caches (restoreState does not reset them)
        and effects then depended on the episode before."""
        t, c = self.task, self.client
        ph = t.physics
        x, y = t.position_mm
        self.object = self._body(self._object_shape, t.mass_kg, (x, y, t.table_z_mm + t.size_mm / 2.0),
                                 OBJECT_GROUP, MARKER_GROUP | STATIC_GROUP)
        if start is not None:
            pb.resetBasePositionAndOrientation(self.object, start[0] * MM, start[1], physicsClientId=c)
        pb.changeDynamics(self.object, -1, lateralFriction=ph.lateral_friction,
                          rollingFriction=ph.rolling_friction, spinningFriction=ph.spinning_friction,
                          restitution=ph.restitution, sleepThreshold=ph.sleep_threshold, frictionAnchor=0,
                          activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=c)
        self.marker = self._body(self._marker_shape, 0, PARKED_MM, MARKER_GROUP, OBJECT_GROUP)
        if start is not None:
            self._sleep()

    # -- queries ------------------------------------------------------------------------
    def _sleep(self):
        pb.changeDynamics(self.object, -1, activationState=pb.ACTIVATION_STATE_SLEEP, physicsClientId=self.client)

    def _object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = pb.getBasePositionAndOrientation(self.object, physicsClientId=self.client)
        return np.array(pos) / MM, np.array(quat)

    def physics_path(self, time_s: np.ndarray, marker_mm: np.ndarray) -> np.ndarray:
        """The marker path at the physics rate over [time_s[0], time_s[-1]] (linear interpolation)."""
        dt = self.task.physics.time_step_s
        n = int(np.floor((time_s[-1] - time_s[0]) / dt + 1e-9)) + 1
        ts = time_s[0] + np.arange(n) * dt
        return np.stack([np.interp(ts, time_s, marker_mm[:, k]) for k in range(3)], axis=1)

    def _near(self, path: np.ndarray, obj: np.ndarray) -> np.ndarray:
        """Per point of `path`: is the marker within reach of an object resting at `obj`?"""
        return np.sum((path - obj) ** 2, axis=1) < self.reach_mm ** 2

    def can_touch(self, time_s, marker_mm) -> bool:
        """The prefilter: does the marker ever come within reach of the resting object?"""
        path = self.physics_path(np.asarray(time_s, float), np.asarray(marker_mm, float))
        return bool(self._near(path[1:], self.start_mm).any())

    def _surely_out_of_reach(self, marker_mm) -> bool:
        """Cheap bound on the raw samples: every interpolated point lies within half a sample
        step of a sample, so if all samples are that much beyond reach, none is near."""
        dist2 = np.sum((marker_mm - self.start_mm) ** 2, axis=1)
        half_step = 0.5 * np.sqrt(np.max(np.sum(np.diff(marker_mm, axis=0) ** 2, axis=1), initial=0.0))
        return bool(np.sqrt(dist2.min()) - half_step >= self.reach_mm)

    def _null_result(self, n_samples: int, record: bool) -> SceneResult:
        if not record:
            return SceneResult(NULL_EFFECT.copy(), False, None, 0)
        return SceneResult(NULL_EFFECT.copy(), False, None, 0, np.repeat(self.start_mm[None], n_samples, axis=0),
                           np.repeat(self.start_quat[None], n_samples, axis=0))

    # -- the episode --------------------------------------------------------------------
    def run(self, time_s, marker_mm, prefilter: bool = True, early_stop: bool = True,
            record: bool = False) -> SceneResult:
        """Replay a marker path (mm, base frame, at times time_s) from the start state.

        prefilter: no physics at all when the marker never comes within reach (an object that
        is never touched has not moved). early_stop: skip the steps where the object sleeps and
        the marker cannot wake it (before the first approach, between approaches, and once the
        object rests for good): a sleeping body is not integrated, so they change nothing. Both
        are exact (tested); both off is full physics, every step.
        """
        time_s = np.asarray(time_s, dtype=float)
        marker_mm = np.asarray(marker_mm, dtype=float)
        if prefilter and self._surely_out_of_reach(marker_mm):
            return self._null_result(len(time_s), record)
        path = self.physics_path(time_s, marker_mm)
        if prefilter and not self._near(path[1:], self.start_mm).any():
            return self._null_result(len(time_s), record)
        ep = Episode(self, time_s, path, record)
        i = ep.next_approach(0) if early_stop else 0
        if i is None:  # the marker never comes close enough to wake the object
            return self._null_result(len(time_s), record)
        self._rebuild()
        while i is not None and i < ep.n_steps:
            i = self._contact_phase(ep, i, until_rest=early_stop)
            if ep.resting and early_stop:
                i = ep.next_approach(i)
        return ep.result()

    def _rebuild(self):
        """Fresh object (asleep at the start pose) and marker: no contact cache survives."""
        pb.removeBody(self.object, physicsClientId=self.client)
        pb.removeBody(self.marker, physicsClientId=self.client)
        self._add_movers((self.start_mm, self.start_quat))

    def _contact_phase(self, ep: "Episode", i: int, until_rest: bool) -> int:
        """Simulate from step i (the marker within wake distance of a resting object, or any
        step in full physics) until the rest rule puts the object to sleep (`until_rest`) or
        the path ends; returns the next step to consider. Each step: the marker follows the
        path within reach of the object and is parked out of it, a resting object is woken
        when a touch is possible within one step, Bullet steps, the first contact is looked
        for, and an awake object is read back for the rest rule."""
        c, marker, body = self.client, self.marker, self.object
        reset_pose, reset_vel, step = pb.resetBasePositionAndOrientation, pb.resetBaseVelocity, pb.stepSimulation
        get_vel, get_pose, contacts = pb.getBaseVelocity, pb.getBasePositionAndOrientation, pb.getContactPoints
        identity, zero = (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
        reach2, wake2, rest = self.reach_mm ** 2, ep.wake2, ep.rest_rule
        first, targets, velocity, ahead = ep.marker_lists(i)
        ox, oy, oz = ep.object_mm
        n = ep.n_steps
        while i < n:
            k = 3 * (i - first)
            px, py, pz = ahead[k:k + 3]
            d2 = (px - ox) ** 2 + (py - oy) ** 2 + (pz - oz) ** 2
            close = d2 < reach2
            # The client id goes by position in this loop: pybullet parses a keyword argument at
            # about 1.5 us a call, as much as the rest of the step's bookkeeping.
            if close:
                reset_pose(marker, targets[k:k + 3], identity, c)
                reset_vel(marker, velocity[k:k + 3], zero, c)
                ep.parked = False
            elif not ep.parked:  # out of reach: it cannot touch, so keep it out of the way
                reset_pose(marker, PARKED, identity, c)
                reset_vel(marker, zero, zero, c)
                ep.parked = True
            if ep.resting and d2 < wake2:
                pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=c)
                ep.resting = False
                rest.restart()
            step(c)
            ep.stepped += 1
            if close and not ep.touched:
                for point in contacts(marker, body, physicsClientId=c):
                    if point[8] <= 0.0:  # contact distance: touching or penetrating
                        ep.touch(i)
                        break
            i += 1
            if not ep.resting:
                pos, ep.quat = get_pose(body, c)
                ox, oy, oz = pos[0] / MM, pos[1] / MM, pos[2] / MM
                ep.object_mm = (ox, oy, oz)
                if close:  # the marker within reach: the object is not at rest
                    rest.restart()
                elif rest.at_rest(*get_vel(body, c)):
                    self._sleep()
                    ep.fall_asleep()
                    if until_rest:
                        ep.keep(i)
                        return i
            if ep.record:
                ep.keep(i)
        return i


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

    def __init__(self, scene: Scene, time_s: np.ndarray, path: np.ndarray, record: bool):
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
        self._lists = None
        self.rest_rule = RestRule(scene.task.physics)
        self.object_mm = tuple(scene.start_mm.tolist())
        self.quat = scene.start_quat
        self.resting, self.parked = True, True  # asleep at the start pose; marker parked
        self.touched, self.first_contact, self.stepped = False, None, 0
        self._near = self._wakeable = None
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
            obj = np.asarray(self.object_mm)
            d2 = np.sum((self.path[1:] - obj) ** 2, axis=1)
            self._near, self._wakeable = d2 < self.scene.reach_mm ** 2, d2 < self.wake2
        later = np.flatnonzero(self._wakeable[i:])
        if later.size == 0:
            return None
        wake = i + int(later[0])
        away = np.flatnonzero(~self._near[i:wake])
        start = i + int(away[-1]) + 1 if away.size else i
        self.keep(start)
        return start

    def marker_lists(self, first: int) -> tuple[int, list, list, list]:
        """(first step, targets m, velocities m/s, positions mm): flat lists from step `first`
        on, built once, when the episode needs physics (later calls never ask for earlier
        steps). Plain Python floats in the loop: numpy scalar arithmetic costs more than the
        physics; nested tolist() of 2400 rows costs more than the stepping it serves."""
        if self._lists is None:
            ahead = self.path[1 + first:]
            self._lists = (first, (ahead * MM).ravel().tolist(),
                           (self._steps[first:] * (MM / self.dt)).ravel().tolist(), ahead.ravel().tolist())
        return self._lists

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


_SCENES: dict[str, Scene] = {}


def scene_for(task: Task) -> Scene:
    """One cached scene per task definition in this process (building one settles physics)."""
    key = task.to_json()
    if key not in _SCENES:
        _SCENES[key] = Scene(task)
    return _SCENES[key]


def run_marker_path(time_s, marker_mm, task: Task, prefilter: bool = True, early_stop: bool = True,
                    record: bool = False) -> SceneResult:
    """Run a marker path (simulated or captured on hardware) through the task's scene."""
    return scene_for(task).run(time_s, marker_mm, prefilter=prefilter, early_stop=early_stop, record=record)

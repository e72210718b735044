"""The interaction scene (docs/method.md section 4): pybullet DIRECT, only the marker touches the object.

SI units inside pybullet, mm at the interface. The object sleeps at rest (a sleeping rigid body
is not integrated): at the start, and again once it has been slower than physics.rest_speed_mm_s
for physics.rest_time_s with the marker out of reach (the rest rule, part of the scene model in
every mode).
The marker wakes it when it comes within touching range. An object that is never touched has
not moved, so its effect is exactly the null effect: the prefilter, which skips physics when the
marker never comes within reach, is exact; so is the early stop, which skips the steps where the
object sleeps and the marker is out of reach. The world (table, arena, marker) is built once per
scene; each episode starts with a fresh object and the marker put back into the world
(`_rebuild`): restoreState leaves Bullet's contact caches behind, and effects then depended on
the episode before.
"""

from __future__ import annotations

import numpy as np
from ._bullet import pb, physics_client

from .episode import MM, Episode, SceneResult
from .task import Task

# Collision groups: the object collides with the marker and the static arena; nothing else.
OBJECT_GROUP, MARKER_GROUP, STATIC_GROUP = 0b001, 0b010, 0b100
# Beyond pybullet's contact breaking threshold (20 mm) and AABB margins: no manifold can exist.
REACH_MARGIN_MM = 30.0
WALL_THICKNESS_MM = 20.0
SETTLE_TIME_S = 1.0
PARKED_MM = (0.0, 0.0, -10000.0)  # far below the table, out of every body's reach
PARKED = tuple(v * MM for v in PARKED_MM)
NULL_EFFECT = np.zeros(3)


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
        pose, awake, to settle) and the marker, parked."""
        self._add_object(start)
        self.marker = self._body(self._marker_shape, 0, PARKED_MM, MARKER_GROUP, OBJECT_GROUP)
        if start is not None:
            self._sleep()

    def _add_object(self, start=None):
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

    @staticmethod
    def _dist2(path: np.ndarray, obj) -> np.ndarray:
        """Per point of `path`: squared distance (mm^2) to an object resting at `obj`."""
        return np.sum((path - np.asarray(obj)) ** 2, axis=1)

    def _near(self, path: np.ndarray, obj: np.ndarray) -> np.ndarray:
        """Per point of `path`: is the marker within reach of an object resting at `obj`?"""
        return self._dist2(path, obj) < self.reach_mm ** 2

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
        d2 = self._dist2(path[1:], self.start_mm)
        if prefilter and not (d2 < self.reach_mm ** 2).any():
            return self._null_result(len(time_s), record)
        ep = Episode(self, time_s, path, record, d2)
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
        """A fresh object, asleep at the start pose, and the marker parked and put back into the
        world: no contact cache survives. Bodies that lived through an episode keep Bullet's
        contact caches (restoreState does not reset them), and effects then depended on the
        episode before. Removing the object drops its manifolds and pairs; setting the marker's
        collision filter again takes it out of the world and adds it back, which drops its own.
        The marker is not created anew (pybullet serialises every body it creates, about
        0.1 ms): the effects are those of a fresh marker, bit for bit (tested; a reused object
        is not the same: its effects differ)."""
        c = self.client
        pb.removeBody(self.object, physicsClientId=c)
        self._add_object((self.start_mm, self.start_quat))
        pb.setCollisionFilterGroupMask(self.marker, -1, MARKER_GROUP, OBJECT_GROUP, physicsClientId=c)
        pb.resetBasePositionAndOrientation(self.marker, PARKED, (0.0, 0.0, 0.0, 1.0), physicsClientId=c)
        pb.resetBaseVelocity(self.marker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
        self._sleep()

    def _contact_phase(self, ep: Episode, i: int, until_rest: bool) -> int:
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
        ox, oy, oz = ep.object_mm
        n = ep.n_steps
        first = end = i
        while i < n:
            if i == end:  # the next stretch of the path as plain floats
                first, (targets, velocity, ahead) = i, ep.marker_lists(i)
                end = min(i + ep.chunk, n)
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

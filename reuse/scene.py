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
from ._bullet import pb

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
        self.client = pb.connect(pb.DIRECT)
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
        the marker is out of reach (before the first approach, and once the object rests again):
        a sleeping body is not integrated, so they change nothing. Both are exact (tested); both
        off is full physics, every step.
        """
        time_s = np.asarray(time_s, dtype=float)
        marker_mm = np.asarray(marker_mm, dtype=float)
        if prefilter and self._surely_out_of_reach(marker_mm):
            return self._null_result(len(time_s), record)
        path = self.physics_path(time_s, marker_mm)
        n_steps = path.shape[0] - 1
        obj = self.start_mm.copy()
        reach2 = self.reach_mm ** 2
        near = self._near(path[1:], obj)
        steps = np.diff(path, axis=0)
        step_mm = np.sqrt(np.sum(steps ** 2, axis=1))
        # Wake only when a touch is possible within one step: a woken, untouched object would
        # otherwise pick up solver drift.
        wake2 = (self.touch_mm + step_mm.max(initial=0.0) + WAKE_MARGIN_MM) ** 2
        if prefilter and not near.any():
            return self._null_result(len(time_s), record)

        c = self.client
        dt = self.task.physics.time_step_s
        pb.removeBody(self.object, physicsClientId=c)
        pb.removeBody(self.marker, physicsClientId=c)
        self._add_movers((self.start_mm, self.start_quat))
        marker, body = self.marker, self.object
        # Plain Python floats in the loop: numpy scalar arithmetic costs more than the physics.
        # Flat lists: nested tolist() of 2400 rows costs more than the stepping it serves.
        targets = (path[1:] * MM).ravel().tolist()
        velocity = (steps * (MM / dt)).ravel().tolist()
        ahead = path[1:].ravel().tolist()
        reset_pose, reset_vel, step = pb.resetBasePositionAndOrientation, pb.resetBaseVelocity, pb.stepSimulation
        get_vel, get_pose, contacts = pb.getBaseVelocity, pb.getBasePositionAndOrientation, pb.getContactPoints
        wake_up = pb.ACTIVATION_STATE_WAKE_UP
        ph = self.task.physics
        rest_v2 = (ph.rest_speed_mm_s * MM) ** 2
        rest_w2 = ph.rest_spin_rad_s ** 2
        rest_steps = max(1, int(round(ph.rest_time_s / dt)))
        identity = (0.0, 0.0, 0.0, 1.0)
        trace = np.empty((n_steps + 1, 3)) if record else None
        quats = np.empty((n_steps + 1, 4)) if record else None
        quat = self.start_quat
        if record:
            trace[0], quats[0] = obj, quat
        ox, oy, oz = obj.tolist()
        # resting: the object sleeps (start state, or at rest by the rest rule). A sleeping body is
        # not integrated, so its steps with the marker out of reach change nothing: skippable.
        resting = True
        touched, first_contact, stepped, last = False, None, 0, 0
        # parked_seen: the marker is parked and a step has run since, so Bullet has dropped its
        # pair with the object; only then is skipping identical to stepping.
        parked, parked_seen, still = True, True, 0
        i = 0
        while i < n_steps:
            if resting and early_stop and parked_seen and not near[i]:
                later = np.flatnonzero(near[i:])
                if later.size == 0:
                    break
                i += int(later[0])
            if record and i > last:
                trace[last + 1:i + 1], quats[last + 1:i + 1] = obj, quat
            k = 3 * i
            px, py, pz = ahead[k:k + 3]
            d2 = (px - ox) ** 2 + (py - oy) ** 2 + (pz - oz) ** 2
            close = d2 < reach2
            if close:
                reset_pose(marker, targets[k:k + 3], identity, physicsClientId=c)
                reset_vel(marker, velocity[k:k + 3], (0.0, 0.0, 0.0), physicsClientId=c)
                parked = False
            elif not parked:  # out of reach: it cannot touch, so keep it out of the way
                reset_pose(marker, PARKED, identity, physicsClientId=c)
                reset_vel(marker, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=c)
                parked = True
            if resting and d2 < wake2:
                pb.changeDynamics(body, -1, activationState=wake_up, physicsClientId=c)
                resting, still = False, 0
            step(physicsClientId=c)
            stepped += 1
            parked_seen = parked
            if close and not touched:
                for point in contacts(marker, body, physicsClientId=c):
                    if point[8] <= 0.0:  # contact distance: touching or penetrating
                        touched, first_contact = True, (i + 1) * dt + time_s[0]
                        break
            if not resting:
                v, w = get_vel(body, physicsClientId=c)
                pos, quat = get_pose(body, physicsClientId=c)
                ox, oy, oz = pos[0] / MM, pos[1] / MM, pos[2] / MM
                obj = np.array([ox, oy, oz])
                slow = (v[0] ** 2 + v[1] ** 2 + v[2] ** 2 < rest_v2
                        and w[0] ** 2 + w[1] ** 2 + w[2] ** 2 < rest_w2)
                still = still + 1 if slow and not close else 0
                if still >= rest_steps:  # the rest rule: slow, marker away -> the object sleeps
                    self._sleep()
                    resting = True
                    near = self._near(path[1:], obj)
            if record:
                trace[i + 1], quats[i + 1] = obj, quat
            last = i + 1
            i += 1
        if record and last < n_steps:
            trace[last + 1:], quats[last + 1:] = obj, quat
        if not touched:  # an untouched object has not moved: no solver drift counts as an effect
            obj = self.start_mm.copy()
            if record:
                trace[:], quats[:] = obj, self.start_quat
        effect = np.array([obj[0] - self.start_mm[0], obj[1] - self.start_mm[1], float(touched)])
        if not record:
            return SceneResult(effect, touched, first_contact, stepped)
        steps = np.minimum(np.round((time_s - time_s[0]) / dt).astype(int), n_steps)
        return SceneResult(effect, touched, first_contact, stepped, trace[steps], quats[steps])


_SCENES: dict[str, Scene] = {}


def scene_for(task: Task) -> Scene:
    """One cached scene per task definition in this process (building one settles physics)."""
    key = task.to_json()
    if key not in _SCENES:
        _SCENES[key] = Scene(task)
    return _SCENES[key]


def replay(time_s, marker_mm, task: Task, prefilter: bool = True, early_stop: bool = True,
           record: bool = False) -> SceneResult:
    """Run a marker path (simulated or captured on hardware) through the task's scene."""
    return scene_for(task).run(time_s, marker_mm, prefilter=prefilter, early_stop=early_stop, record=record)

"""The interaction scene (SPEC section 4): pybullet DIRECT, only the marker touches the object.

SI units inside pybullet, mm at the interface. The object sleeps at rest (sleeping bodies are
not integrated, so rest is an exact fixed point); the marker wakes it whenever it comes within
`reach` of the object. Steps where the object sleeps and the marker is out of reach therefore
change nothing, and skipping them (the prefilter, and the early stop once the object is at rest
again) gives bit-identical effects to stepping every one of them.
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
        body = pb.createMultiBody(mass, shape, basePosition=[v * MM for v in pos_mm],
                                  physicsClientId=self.client)
        pb.setCollisionFilterGroupMask(body, -1, group, mask, physicsClientId=self.client)
        return body

    def _build(self):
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
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[h * MM] * 3, physicsClientId=c)
        else:
            shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=h * MM, physicsClientId=c)
        x, y = t.position_mm
        self.object = self._body(shape, t.mass_kg, (x, y, t.table_z_mm + h), OBJECT_GROUP,
                                 MARKER_GROUP | STATIC_GROUP)
        pb.changeDynamics(self.object, -1, lateralFriction=ph.lateral_friction,
                          rollingFriction=ph.rolling_friction, spinningFriction=ph.spinning_friction,
                          restitution=ph.restitution, sleepThreshold=ph.sleep_threshold, frictionAnchor=int(t.shape == "cube"),
                          activationState=pb.ACTIVATION_STATE_ENABLE_SLEEPING, physicsClientId=c)
        marker = pb.createCollisionShape(pb.GEOM_SPHERE, radius=t.marker_diameter_mm / 2.0 * MM,
                                         physicsClientId=c)
        self.marker = self._body(marker, 0, (0, 0, -1000), MARKER_GROUP, OBJECT_GROUP)
        # Settle until the object sleeps; that pose is the start state of every episode.
        for _ in range(20000):
            pb.stepSimulation(physicsClientId=c)
            if self._asleep():
                break
        else:  # pragma: no cover - only with absurd physics parameters
            raise RuntimeError(f"task '{t.name}': the object never comes to rest on the table")
        self.start_mm, self.start_quat = self._object_pose()
        self.touch_mm = t.marker_diameter_mm / 2.0 + object_bounding_radius_mm(t)
        self.reach_mm = self.touch_mm + REACH_MARGIN_MM
        self._state = pb.saveState(physicsClientId=c)

    # -- queries ------------------------------------------------------------------------
    def _asleep(self) -> bool:
        lin, ang = pb.getBaseVelocity(self.object, physicsClientId=self.client)
        return lin == (0.0, 0.0, 0.0) and ang == (0.0, 0.0, 0.0)

    def _object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, quat = pb.getBasePositionAndOrientation(self.object, physicsClientId=self.client)
        return np.array(pos) / MM, np.array(quat)

    def physics_path(self, time_s: np.ndarray, marker_mm: np.ndarray) -> np.ndarray:
        """The marker path at the physics rate over [time_s[0], time_s[-1]] (linear interpolation)."""
        dt = self.task.physics.time_step_s
        n = int(np.floor((time_s[-1] - time_s[0]) / dt + 1e-9)) + 1
        ts = time_s[0] + np.arange(n) * dt
        return np.stack([np.interp(ts, time_s, marker_mm[:, k]) for k in range(3)], axis=1)

    def can_touch(self, time_s, marker_mm) -> bool:
        """The prefilter: does the marker ever come within reach of the resting object?"""
        path = self.physics_path(np.asarray(time_s, float), np.asarray(marker_mm, float))
        return bool((np.sum((path - self.start_mm) ** 2, axis=1) < self.reach_mm ** 2).any())

    # -- the episode --------------------------------------------------------------------
    def run(self, time_s, marker_mm, prefilter: bool = True, record: bool = False) -> SceneResult:
        time_s = np.asarray(time_s, dtype=float)
        marker_mm = np.asarray(marker_mm, dtype=float)
        path = self.physics_path(time_s, marker_mm)
        n_steps = path.shape[0] - 1
        obj = self.start_mm.copy()
        reach2 = self.reach_mm ** 2
        near = np.sum((path[1:] - obj) ** 2, axis=1) < reach2
        step_mm = np.sqrt(np.sum(np.diff(path, axis=0) ** 2, axis=1))
        # Wake only when a touch is possible within one step: a woken, untouched object would
        # otherwise pick up solver drift.
        wake2 = (self.touch_mm + step_mm.max(initial=0.0) + WAKE_MARGIN_MM) ** 2
        if prefilter and not near.any():
            if not record:
                return SceneResult(NULL_EFFECT.copy(), False, None, 0)
            return SceneResult(NULL_EFFECT.copy(), False, None, 0, np.repeat(obj[None], len(time_s), axis=0),
                               np.repeat(self.start_quat[None], len(time_s), axis=0))

        c, marker, body = self.client, self.marker, self.object
        dt = self.task.physics.time_step_s
        pb.restoreState(self._state, physicsClientId=c)
        velocity = np.diff(path, axis=0) * (MM / dt)
        path_m = path * MM
        trace = np.empty((n_steps + 1, 3)) if record else None
        quats = np.empty((n_steps + 1, 4)) if record else None
        quat = self.start_quat
        if record:
            trace[0], quats[0] = obj, quat
        asleep, touched, first_contact, stepped, last = True, False, None, 0, 0
        for i in range(n_steps):
            if asleep and not near[i] and prefilter:
                continue  # exact: nothing can change this step
            if record and i > last:
                trace[last + 1:i + 1], quats[last + 1:i + 1] = obj, quat
            pb.resetBasePositionAndOrientation(marker, path_m[i + 1], (0, 0, 0, 1), physicsClientId=c)
            pb.resetBaseVelocity(marker, velocity[i], (0, 0, 0), physicsClientId=c)
            close = near[i] if asleep else np.sum((path[i + 1] - obj) ** 2) < reach2
            if close and np.sum((path[i + 1] - obj) ** 2) < wake2:
                pb.changeDynamics(body, -1, activationState=pb.ACTIVATION_STATE_WAKE_UP, physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
            stepped += 1
            if close and not touched:
                for point in pb.getContactPoints(marker, body, physicsClientId=c):
                    if point[8] <= 0.0:  # contact distance: touching or penetrating
                        touched, first_contact = True, (i + 1) * dt + time_s[0]
                        break
            was_asleep, asleep = asleep, self._asleep()
            if not (was_asleep and asleep):
                obj, quat = self._object_pose()
                if asleep:  # at rest again: where can the rest of the path reach it?
                    near = np.sum((path[1:] - obj) ** 2, axis=1) < reach2
            if record:
                trace[i + 1], quats[i + 1] = obj, quat
            last = i + 1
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


def replay(time_s, marker_mm, task: Task, prefilter: bool = True, record: bool = False) -> SceneResult:
    """Run a marker path (simulated or captured on hardware) through the task's scene."""
    return scene_for(task).run(time_s, marker_mm, prefilter=prefilter, record=record)

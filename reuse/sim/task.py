"""A task is data: the object, the arena and the physics (docs/method.md section 4).

Tasks live in `config/tasks.yaml`; the workflow passes a task as a JSON object so that a change
of one task's values reaches Snakemake through `params:`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from ..errors import ConfigError

# reuse/_config/tasks.yaml links to config/tasks.yaml (the one copy); a wheel holds the file itself.
DEFAULT_TASKS_FILE = (Path(__file__).resolve().parents[1] / "_config" / "tasks.yaml").resolve()
TASKS_FILE_MAX_BYTES = 2**20
SHAPES = ("cube", "ball")


@dataclass(frozen=True)
class Physics:
    time_step_s: float = 1.0 / 240.0
    lateral_friction: float = 0.5
    rolling_friction: float = 1e-4
    spinning_friction: float = 1e-4
    restitution: float = 0.0
    sleep_threshold: float = 1e-3
    solver_iterations: int = 50
    # The rest rule: slower than these for rest_time_s with the marker out of reach, the
    # object sleeps (and the early stop may skip its steps).
    rest_speed_mm_s: float = 1.0
    rest_spin_rad_s: float = 0.05
    rest_time_s: float = 0.1


@dataclass(frozen=True)
class Task:
    name: str
    shape: str
    size_mm: float
    position_mm: tuple[float, float]
    mass_kg: float = 0.05
    table_z_mm: float = 133.0
    arena_mm: float = 300.0
    arena_centre_mm: tuple[float, float] = (245.0, 0.0)
    marker_diameter_mm: float = 11.0
    physics: Physics = field(default_factory=Physics)

    @property
    def sensory_bounds(self):
        """S = [-150, 150] x [-150, 150] x [0, 1] (docs/method.md section 5)."""
        half = self.arena_mm / 2.0
        return [[-half, half], [-half, half], [0.0, 1.0]]

    @property
    def displacement_bounds(self):
        """[[dx lo, hi], [dy lo, hi]]: a sanity limit for a recorded effect, one arena width beyond
        each wall. The walls, not this limit, keep the object in: a marker that pins the object
        against a wall can make Bullet push it through (a few cube2 episodes, near a wall), and
        such an effect is kept as simulated. Anything further is corrupt, not physics."""
        half = 1.5 * self.arena_mm
        return [[c - half - p, c + half - p] for c, p in zip(self.arena_centre_mm, self.position_mm)]

    def to_dict(self) -> dict:
        d = asdict(self)
        d["position_mm"] = list(self.position_mm)
        d["arena_centre_mm"] = list(self.arena_centre_mm)
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_dict(cls, data, source: str = "task") -> "Task":
        """Validate and build; errors name the source, the key and the expected value."""
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a mapping of task keys, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"{source}: unknown key '{unknown[0]}', expected one of {sorted(known)}")
        for key in ("name", "shape", "size_mm", "position_mm"):
            if key not in data:
                raise ConfigError(f"{source}: missing key '{key}'")
        name = data["name"]
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{source}: 'name' must be a non-empty string")
        if name in (".", "..") or name != name.strip() or any(c in "/\\" or not c.isprintable() for c in name):
            raise ConfigError(f"{source}: 'name' is {name!r}, expected a plain name (no slash, control "
                              "character or surrounding space, not . or ..)")
        where = f"{source}: task '{name}'"
        if data["shape"] not in SHAPES:
            raise ConfigError(f"{where}: 'shape' is {data['shape']!r}, expected one of {list(SHAPES)}")
        kwargs = {"name": name, "shape": data["shape"],
                  "position_mm": _xy(data["position_mm"], f"{where}: 'position_mm'")}
        if "arena_centre_mm" in data:
            kwargs["arena_centre_mm"] = _xy(data["arena_centre_mm"], f"{where}: 'arena_centre_mm'")
        for key, lo, hi in (("size_mm", 1.0, 200.0), ("mass_kg", 1e-4, 10.0),
                            ("table_z_mm", -1000.0, 1000.0), ("arena_mm", 50.0, 2000.0),
                            ("marker_diameter_mm", 0.5, 100.0)):
            if key in data:
                kwargs[key] = _number(data[key], f"{where}: '{key}'", lo, hi)
        kwargs["physics"] = _physics(data.get("physics", {}), f"{where}: 'physics'")
        task = cls(**kwargs)
        if task.size_mm > task.arena_mm:
            raise ConfigError(f"{where}: 'size_mm' is {task.size_mm:g}, expected at most 'arena_mm' "
                              f"({task.arena_mm:g}): the object inside its arena")
        room = task.arena_mm / 2.0 - task.size_mm / 2.0  # the object's centre, walls excluded
        for axis, p, c in zip("xy", task.position_mm, task.arena_centre_mm):
            if abs(p - c) > room:
                raise ConfigError(f"{where}: 'position_mm' {axis} is {p:g}, expected a value in "
                                  f"[{c - room:g}, {c + room:g}] (the object inside its arena "
                                  f"{task.arena_mm:g} mm wide around {c:g})")
        _check_reachable(task, where)
        return task


def _number(value, what, lo=-math.inf, hi=math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{what} must be a finite number, got {value!r}")
    if not lo <= value <= hi:
        raise ConfigError(f"{what} is {value!r}, expected a value in [{lo:g}, {hi:g}]")
    return float(value)


def _xy(value, what) -> tuple[float, float]:
    if not (isinstance(value, (list, tuple)) and len(value) == 2):
        raise ConfigError(f"{what} must be [x, y] in mm, got {value!r}")
    return tuple(_number(v, what) for v in value)


_PHYSICS_RANGES = {"time_step_s": (1e-4, 0.05), "lateral_friction": (0.0, 10.0),
                   "rolling_friction": (0.0, 1.0), "spinning_friction": (0.0, 1.0),
                   "restitution": (0.0, 1.0), "sleep_threshold": (0.0, 1.0),
                   "solver_iterations": (1, 1000), "rest_speed_mm_s": (0.0, 1000.0),
                   "rest_spin_rad_s": (0.0, 100.0), "rest_time_s": (0.0, 10.0)}


def _physics(data, where) -> Physics:
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a mapping, got {data!r}")
    unknown = sorted(set(data) - set(_PHYSICS_RANGES))
    if unknown:
        raise ConfigError(f"{where}: unknown key '{unknown[0]}', expected one of {sorted(_PHYSICS_RANGES)}")
    kwargs = {}
    for key, (lo, hi) in _PHYSICS_RANGES.items():
        if key in data:
            value = _number(data[key], f"{where}.{key}", lo, hi)
            if isinstance(Physics.__dataclass_fields__[key].default, int):
                if not isinstance(data[key], int):
                    raise ConfigError(f"{where}.{key} is {data[key]!r}, expected an integer")
                value = data[key]
            kwargs[key] = value
    return Physics(**kwargs)


def load_tasks(path: str | Path | None = None) -> dict[str, Task]:
    """All tasks of a tasks file (default `config/tasks.yaml`), validated."""
    import yaml  # here: the workflow's stage processes get their task as JSON and never load YAML

    from ..files.safefile import read_text

    path = Path(path) if path is not None else DEFAULT_TASKS_FILE
    text = read_text(path, TASKS_FILE_MAX_BYTES, "tasks file", ConfigError)  # never a FIFO, never without end
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({' '.join(str(exc).split())[:200]})") from None
    except RecursionError:
        raise ConfigError(f"{path}: nested too deeply, expected a 'tasks' mapping of task mappings") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("tasks"), dict):
        raise ConfigError(f"{path}: expected a top-level 'tasks' mapping")
    return {name: Task.from_dict({"name": name, **(spec or {})}, source=str(path))
            for name, spec in raw["tasks"].items()}


def resolve_task(spec: str, tasks_file: str | Path | None = None) -> Task:
    """A task from a name in the tasks file, or from a JSON object string."""
    text = spec.strip()
    if text.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"--task: not a valid JSON object ({exc.msg} at char {exc.pos})") from None
        except RecursionError:
            raise ConfigError("--task: JSON nested too deeply, expected an object of task keys") from None
        return Task.from_dict(data, source="--task")
    tasks = load_tasks(tasks_file)
    if text not in tasks:
        raise ConfigError(f"unknown task '{text[:80]}', expected one of {sorted(tasks)}")
    return tasks[text]


def _check_reachable(task: Task, where: str) -> None:
    """Refuse an object the marker touches at rest, where every path starts and ends (every
    command would be salient), or can never reach (none would)."""
    import numpy as np

    from ..robot.arm import forward_kinematics
    from ..robot.description import DH_ROWS

    marker = task.marker_diameter_mm / 2.0
    half = task.size_mm / 2.0
    centre = np.array([*task.position_mm, task.table_z_mm + half])  # resting on the table
    rest = forward_kinematics(np.zeros(len(DH_ROWS) - 1))
    if _gap_mm(task, centre, rest) <= marker:
        raise ConfigError(f"{where}: the object ({task.size_mm:g} mm {task.shape} at "
                          f"{_mm(centre)}) touches the marker at rest ({_mm(rest)}, the tip at the zero "
                          f"pose), expected it clear of the marker by more than its radius {marker:g} mm")
    # The base row and joint 1's offset lie along the base z-axis, which joint 1 turns about; from
    # there each further row moves the tip by at most the length of its (d, r) offset.
    pivot = np.array([0.0, 0.0, DH_ROWS[0, 0] + DH_ROWS[1, 0]])
    reach = abs(DH_ROWS[1, 2]) + float(np.hypot(DH_ROWS[2:, 0], DH_ROWS[2:, 2]).sum())
    if _gap_mm(task, centre, pivot) > reach + marker:
        raise ConfigError(f"{where}: the object ({task.size_mm:g} mm {task.shape} at {_mm(centre)}) is out "
                          f"of the arm's reach, expected its nearest point within {reach + marker:.1f} mm of "
                          f"the shoulder at {_mm(pivot)}")


def _gap_mm(task: Task, centre, point) -> float:
    """Distance from a point to the resting object's surface (0 inside it); a cube rests unrotated."""
    import numpy as np

    offset = np.abs(np.asarray(point, float) - centre)
    half = task.size_mm / 2.0
    if task.shape == "cube":
        return float(np.linalg.norm(np.maximum(offset - half, 0.0)))
    return max(float(np.linalg.norm(offset)) - half, 0.0)


def _mm(xyz) -> str:
    return "(" + ", ".join(f"{v:g}" for v in xyz) + ") mm"


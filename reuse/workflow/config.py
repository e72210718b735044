"""The workflow's config: strict loading (file and line of every key), schema defaults and types,
and the cross checks the schema cannot express. Every error is one ConfigError line naming the
file and line where the key was set (or `--config`), the key and what was expected."""

from __future__ import annotations

import copy
import functools
import glob
import math
import os
import re
from pathlib import Path

import jsonschema
import yaml

from ..errors import ConfigError
from ..sim.task import DEFAULT_TASKS_FILE, Task, load_tasks
from . import safepaths
from ..pairs import Pair

REPO = Path(__file__).resolve().parents[2]
SCHEMA_FILE = REPO / "workflow" / "schemas" / "config.schema.yaml"
MAIN_CONFIG = "config/config.yaml"
_MERGE_TAG = "tag:yaml.org,2002:merge"


# -- strict YAML ----------------------------------------------------------------------------


class _StrictLoader(yaml.SafeLoader):
    """Safe YAML that refuses a key given twice in one mapping (YAML merge keys `<<` aside)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key_node, _ in node.value:
                if key_node.tag == _MERGE_TAG:
                    continue
                key = self.construct_object(key_node, deep=True)
                line = key_node.start_mark.line + 1
                if key in seen:
                    raise ConfigError(f"{self.name}:{line}: key '{key}' given twice (first on line {seen[key]})")
                seen[key] = line
        return super().construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _StrictLoader.construct_mapping)


def _display(path) -> str:
    """A path as the user gave it, or relative to the working directory when below it."""
    path = Path(path)
    if path.is_absolute():
        try:
            return str(path.relative_to(Path.cwd()))
        except ValueError:
            return str(path)
    return str(path)


def _lines(node, prefix: str, where: str, out: dict) -> None:
    """Record `key.path -> (file:line, is_mapping)` for every key of a composed YAML node."""
    if isinstance(node, yaml.MappingNode):
        for key_node, value in node.value:
            if key_node.tag == _MERGE_TAG or not isinstance(key_node, yaml.ScalarNode):
                continue
            path = f"{prefix}{key_node.value}"
            out[path] = (f"{where}:{key_node.start_mark.line + 1}", isinstance(value, yaml.MappingNode))
            _lines(value, path + ".", where, out)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            out[f"{prefix}{i}"] = (f"{where}:{item.start_mark.line + 1}", isinstance(item, yaml.MappingNode))
            _lines(item, f"{prefix}{i}.", where, out)


def load_file(path) -> tuple[dict, dict]:
    """One config file, strictly: (its mapping, key path -> (file:line, is_mapping))."""
    name = _display(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{name}: config file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{name}: cannot read config file ({getattr(exc, 'strerror', None) or exc})") from None
    loader = _StrictLoader(text)
    loader.name = name
    try:
        data = loader.get_single_data()
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        context = f", {exc.context} on line {exc.context_mark.line + 1}" if exc.context and exc.context_mark else ""
        raise ConfigError(f"{name}:{mark.line + 1}: not valid YAML: {exc.problem or exc.context}{context}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{name}: not valid YAML ({exc})") from None
    finally:
        loader.dispose()
    if data is None:
        return {}, {}
    if not isinstance(data, dict):
        raise ConfigError(f"{name}:1: expected a mapping of config keys at the top level, got {type(data).__name__}")
    lines = {}
    _lines(node, "", name, lines)
    return data, lines


def merge(base: dict, over: dict) -> dict:
    """Snakemake's merge of config files: mappings key by key, anything else replaced."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


class Sources:
    """Where each key was last set: `file:line`, or `--config`."""

    def __init__(self):
        self._at = {}

    def add(self, lines: dict) -> None:
        for path, (where, is_mapping) in lines.items():
            if not is_mapping:  # a replaced value or list forgets what the earlier file had below it
                self._at = {k: v for k, v in self._at.items() if not k.startswith(path + ".")}
            self._at[path] = where

    def add_overrides(self, values: dict, prefix: str = "") -> None:
        for key, value in values.items():
            path = f"{prefix}{key}"
            if not isinstance(value, dict):  # a replaced value: its parts come from --config too
                self._at = {k: v for k, v in self._at.items() if not k.startswith(path + ".")}
            self._at[path] = "--config"
            if isinstance(value, dict):
                self.add_overrides(value, path + ".")

    def where(self, key: str) -> str | None:
        parts = key.split(".")
        for i in range(len(parts), 0, -1):
            if ".".join(parts[:i]) in self._at:
                return self._at[".".join(parts[:i])]
        return None


# Top-level keys that were renamed: an old config is refused with the new name, never guessed.
RENAMED = {"n": "interactions"}


def _renamed(data: dict, lines: dict, where: str) -> None:
    for old, new in RENAMED.items():
        if old in data:
            at = lines.get(old, (where, False))[0] if lines else where
            raise ConfigError(f"{at}: key '{old}' is now '{new}'")


def load(files, overrides: dict | None = None) -> tuple[dict, Sources]:
    """Merge config files in order, then `--config` values; validate with defaults filled in."""
    cfg, sources = {}, Sources()
    for f in files:
        data, lines = load_file(f)
        _renamed(data, lines, _display(f))
        cfg = merge(cfg, data)
        sources.add(lines)
    if overrides:
        _renamed(overrides, {}, "--config")
        overrides = typed_overrides(overrides)
        cfg = merge(cfg, overrides)
        sources.add_overrides(overrides)
    return validate(cfg, sources), sources


def _deref(sub: dict, root: dict) -> dict:
    if "$ref" in sub:
        return {**root["$defs"][sub["$ref"].split("/")[-1]], **{k: v for k, v in sub.items() if k != "$ref"}}
    return sub


def _subschema(root: dict, path) -> dict | None:
    sub = root
    for part in path:
        sub = _deref(sub, root)
        if isinstance(part, str) and part in sub.get("properties", {}):
            sub = sub["properties"][part]
        elif isinstance(part, int) and isinstance(sub.get("items"), dict):
            sub = sub["items"]
        elif isinstance(part, str) and isinstance(sub.get("additionalProperties"), dict):
            sub = sub["additionalProperties"]
        else:
            return None
    return _deref(sub, root)


def typed_overrides(values, path=(), root: dict | None = None):
    """`--config` values below the top level arrive as strings (Snakemake parses them with
    YAML's BaseLoader): read each as YAML where the schema expects no string there."""
    root = root or schema()
    if isinstance(values, dict):
        return {k: typed_overrides(v, (*path, k), root) for k, v in values.items()}
    if isinstance(values, list):
        return [typed_overrides(v, (*path, i), root) for i, v in enumerate(values)]
    if isinstance(values, str):
        sub = _subschema(root, path)
        types = sub.get("type", []) if sub is not None else ["string"]
        types = [types] if isinstance(types, str) else types
        if "null" in types and values in ("null", "Null", "NULL", "~"):
            return None  # YAML's null, also where a string would do (`runs_dir: null`)
        if "string" not in types and not any(isinstance(e, str) for e in sub.get("enum", [])):
            try:
                return yaml.safe_load(values)
            except yaml.YAMLError:
                return values
    return values


# -- validation -----------------------------------------------------------------------------


def error(key: str, message: str, sources: Sources | None = None) -> ConfigError:
    where = sources.where(key) if sources is not None else None
    return ConfigError(f"{where + ': ' if where else ''}key '{key}': {message}")


def _with_defaults(validator_class):
    """A validator that fills in each property's `default` before checking it, takes an integer
    to be an int (JSON Schema also lets 2.0 through, which the stages would truncate), and reads
    a pattern's final `$` as the end of the text, as JSON Schema means it (Python's `$` also
    matches before a final newline)."""
    check_properties = validator_class.VALIDATORS["properties"]

    def properties(validator, props, instance, schema):
        if isinstance(instance, dict):
            for name, sub in props.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
        yield from check_properties(validator, props, instance, schema)

    def pattern(validator, patrn, instance, schema):
        ends = patrn.endswith("$") and not patrn.endswith("\\$")
        if isinstance(instance, str) and not re.search(patrn[:-1] + "\\Z" if ends else patrn, instance):
            yield jsonschema.ValidationError(f"{instance!r} does not match {patrn!r}")

    types = validator_class.TYPE_CHECKER.redefine(
        "integer", lambda _checker, value: isinstance(value, int) and not isinstance(value, bool))
    return jsonschema.validators.extend(validator_class, {"properties": properties, "pattern": pattern},
                                        type_checker=types)


def _key(path) -> str:
    return ".".join(str(p) for p in path) or "<top level>"


def schema() -> dict:
    """The config schema, a copy of its own for each caller (a parse reads it several times)."""
    return copy.deepcopy(_parsed_schema(SCHEMA_FILE.read_text()))


@functools.lru_cache(maxsize=4)
def _parsed_schema(text: str) -> dict:
    return yaml.safe_load(text)


def _finite(value, path, sources) -> None:
    """NaN compares false with every bound, so the schema's ranges would let it through."""
    if isinstance(value, dict):
        for k, v in value.items():
            _finite(v, path + [k], sources)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _finite(v, path + [i], sources)
    elif isinstance(value, float) and not math.isfinite(value):
        raise error(_key(path), f"{value} is not a finite number", sources)


def validate(cfg: dict, sources: Sources | None = None) -> dict:
    """Fill defaults, check types and ranges against the schema, then the semantics (in place)."""
    _finite(cfg, [], sources)
    sch = schema()
    validator = _with_defaults(jsonschema.Draft202012Validator)(sch)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        err = jsonschema.exceptions.best_match(errors)
        path = list(err.absolute_path)
        if err.validator == "additionalProperties" and err.instance is not None:
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            raise error(_key(path + extra[:1]), f"unknown key (expected one of {sorted(err.schema['properties'])})",
                        sources)
        raise error(_key(path), err.message, sources)
    check_semantics(cfg, sources)
    return cfg


def _known_task(name, tasks, key, sources) -> None:
    if name not in tasks:
        raise error(key, f"unknown task '{name}', expected one of {sorted(tasks)}", sources)


def check_semantics(cfg: dict, sources: Sources | None = None) -> None:
    """What the schema cannot say: cross references, budgets, recorded runs on disk."""
    tasks, n, reps = cfg["tasks"], cfg["interactions"], cfg["repetitions"]
    problem = safepaths.output_dir_problem(cfg["output_dir"], REPO)
    if problem:
        raise error("output_dir", problem, sources)
    if cfg["explore"]["k_boot"] > n:
        raise error("explore.k_boot", f"{cfg['explore']['k_boot']} exceeds interactions = {n}", sources)
    for name, spec in tasks.items():
        task_json(name, spec, sources)
        if spec["backend"] == "hardware":
            if not spec.get("runs_dir"):
                raise error(f"tasks.{name}.runs_dir", "backend hardware needs a folder of recorded run files", sources)
            recorded_runs(spec["runs_dir"], f"tasks.{name}.runs_dir", reps, sources)
    for i, pair in enumerate(cfg["pairs"]):
        for end in ("source", "target"):
            _known_task(pair[end], tasks, f"pairs.{i}.{end}", sources)
        if tasks[pair["target"]]["backend"] == "hardware" and not pair.get("runs_dir"):
            raise error(f"pairs.{i}.runs_dir", f"target '{pair['target']}' has backend hardware, so its REUSE runs "
                        "must be recorded: give runs_dir", sources)
        if pair.get("runs_dir"):
            recorded_runs(pair["runs_dir"], f"pairs.{i}.runs_dir", reps, sources)
    pairs = [Pair.of(p) for p in cfg["pairs"]]
    if len(set(pairs)) != len(pairs):
        raise error("pairs", "a source -> target pair is listed twice", sources)
    for window in ("early_window", "late_window"):
        t0, t1 = cfg["plots"][window]
        if not t0 <= t1 <= n:
            raise error(f"plots.{window}", f"[{t0}, {t1}] must satisfy t0 <= t1 <= interactions = {n}", sources)
    for last in ("end_window", "effects_window"):
        if cfg["plots"][last] > n:
            raise error(f"plots.{last}", f"{cfg['plots'][last]} exceeds interactions = {n}", sources)
    for fig in ("fig4", "fig6", "fig7"):
        ref = cfg["plots"][fig]
        for end in ("source", "target"):
            _known_task(ref[end], tasks, f"plots.{fig}.{end}", sources)
        if Pair.of(ref) not in pairs:
            raise error(f"plots.{fig}", f"pair {ref['source']} -> {ref['target']} is not in pairs", sources)
        if ref.get("repetition", 0) >= reps:
            raise error(f"plots.{fig}.repetition", f"{ref['repetition']} >= repetitions = {reps}", sources)
    if tasks[cfg["plots"]["fig4"]["target"]]["backend"] != "sim":
        raise error("plots.fig4.target", "Fig. 4 re-executes a command, so its target must be a sim task", sources)
    sweep = cfg["sweep"]
    for i, pair in enumerate(sweep["pairs"]):
        for end in ("source", "target"):
            _known_task(pair[end], tasks, f"sweep.pairs.{i}.{end}", sources)
            if sweep["enabled"] and tasks[pair[end]]["backend"] != "sim":
                raise error(f"sweep.pairs.{i}.{end}", "the sweep runs EXPLORE, so it needs sim tasks", sources)
    for i, k in enumerate(sweep["k_boot"]):
        if k > n:
            raise error(f"sweep.k_boot.{i}", f"{k} exceeds interactions = {n}", sources)


def recorded_runs(folder, key, reps, sources: Sources | None = None) -> list[str]:
    """The recorded run files of a folder, in name order; at least one per repetition, each
    with a plain name."""
    problem = safepaths.path_text_problem(folder)
    if problem:
        raise error(key, problem, sources)
    if not os.path.isdir(folder):
        raise error(key, f"folder '{folder}' does not exist", sources)
    files = sorted(glob.glob(os.path.join(glob.escape(folder), "*.parquet")))
    for f in files:
        problem = safepaths.run_file_problem(os.path.basename(f))
        if problem:
            raise error(key, f"{problem} (in folder '{folder}')", sources)
    if len(files) < reps:
        raise error(key, f"folder '{folder}' holds {len(files)} run files (*.parquet), expected >= {reps}", sources)
    return files[:reps]


# -- tasks ----------------------------------------------------------------------------------
# A task named as in config/tasks.yaml starts from that definition (the one source of the
# named tasks); the keys given in the config override it, `physics` key by key.
WORKFLOW_TASK_KEYS = ("backend", "runs_dir")


@functools.lru_cache(maxsize=1)
def _named_tasks(path=DEFAULT_TASKS_FILE) -> dict:
    load_file(path)  # strictly first: a key given twice there is one line with its line number
    return {name: task.to_dict() for name, task in load_tasks(path).items()}


def task_spec(name: str, spec: dict) -> dict:
    """The task's full description: the tasks file's entry under the config's keys."""
    named = _named_tasks()
    base = named[name] if name in named else {"name": name}
    return merge(base, {k: v for k, v in spec.items() if k not in WORKFLOW_TASK_KEYS})


def task_json(name: str, spec: dict, sources: Sources | None = None) -> str:
    """The task as canonical JSON (sorted keys, every default explicit) for `--task`."""
    try:
        return Task.from_dict(task_spec(name, spec), source=f"config tasks.{name}").to_json()
    except ConfigError as exc:
        where = sources.where(f"tasks.{name}") if sources is not None else None
        raise ConfigError(f"{where + ': ' if where else ''}{exc}") from None

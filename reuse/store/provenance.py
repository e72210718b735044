"""Figure lineage: the `*.provenance.json` sidecar of each figure, and its verification.

A sidecar lists the figure files and every input file with its sha256, followed back through the
`inputs` {path: sha256} each Parquet file's `reuse` metadata records (evaluations -> runs -> bins
-> source runs), plus the parameters, config hash, code versions and package versions.
`verify` re-hashes every file on disk and names each one that changed since the figure was drawn
(or that had already changed when its consumer was computed); it then follows the `inputs` each
file on disk records, not the sidecar's copy of them, so an edited sidecar cannot vouch for a
swapped file. `check_seed` is the one check that a run is the repetition asked for.

Paths are stored as given to the workflow (relative to its working directory, the "root"); the
sidecar also stores its own relative path, so the root is found again if the tree moves. Nothing
in a sidecar depends on the time or the host, so a rerun gives the same bytes and a published
figure's lineage can be checked by hash alone.
"""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass
from importlib import metadata as _metadata
from pathlib import Path

from ..files.atomic import atomic_path
from .runfiles import sha256_file
from ..errors import ReuseError, RunFileError
from .sidecar import MAX_DEPTH, ProvenanceError, Shape, is_path, is_sha, read_json, shown

SCHEMA = "provenance"
SCHEMA_VERSION = 1
SUFFIX = ".provenance.json"
PACKAGES = ("numpy", "scipy", "pandas", "pyarrow", "pybullet", "matplotlib", "seaborn", "snakemake",
            "jsonschema", "PyYAML")


def sidecar_path(figure) -> Path:
    """data/plots/fig5.png -> data/plots/fig5.provenance.json (shared by the PNG and the SVG)."""
    figure = Path(figure)
    return figure.with_name(figure.stem + SUFFIX)


def package_versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = _metadata.version(name)
        except _metadata.PackageNotFoundError:
            out[name] = None
    from .. import __version__

    out["reuse"] = __version__
    return out


def file_metadata(path: Path) -> dict | None:
    """The `reuse` metadata of a Parquet file, or a JSON file's own object; None otherwise."""
    if path.suffix == ".parquet":
        from .parquetio import read_metadata

        try:
            raw = read_metadata(path)
            return json.loads(raw) if raw else None
        except (ReuseError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ProvenanceError(f"{path}: not a readable Parquet file ({exc})" if not isinstance(exc, ReuseError)
                                  else str(exc)) from None
    if path.suffix == ".json":
        data = read_json(path, "JSON input")
        return data if isinstance(data, dict) else None
    return None


_SUMMARY_KEYS = ("schema", "kind", "seed", "backend", "code_version")



class _Walker:
    """Builds lineage nodes, hashing each file once."""

    def __init__(self, root: Path):
        self.root = root
        self.cache: dict[str, tuple[str, dict | None]] = {}

    def resolve(self, path: str) -> Path:
        p = Path(path)
        return p if p.is_absolute() else self.root / p

    def node(self, path: str, recorded: str | None = None, depth: int = 0) -> dict:
        if depth > MAX_DEPTH:
            raise ProvenanceError(f"{path}: lineage deeper than {MAX_DEPTH} levels (a cycle?)")
        full = self.resolve(path)
        if path not in self.cache:
            if not full.is_file():
                raise ProvenanceError(f"{path}: input file not found (looked in {self.root})")
            self.cache[path] = (sha256_file(full), file_metadata(full))
        sha, meta = self.cache[path]
        node = {"path": path, "sha256": sha}
        if recorded is not None:
            node["recorded_sha256"] = recorded
        if meta:
            for key in _SUMMARY_KEYS:
                if key in meta:
                    node[key] = meta[key]
            task = meta.get("task")
            if isinstance(task, dict):
                node["task"] = task.get("name")
                node["task_definition"] = task
            if "params" in meta:
                node["params"] = meta["params"]
            inputs = meta.get("inputs") or {}
            if isinstance(inputs, dict) and inputs:
                node["inputs"] = [self.node(p, s, depth + 1) for p, s in sorted(inputs.items())]
        return node


def check_seed(path, meta: dict, expected: int | None) -> None:
    """Refuse a run that is not the one asked for (another repetition's file put in its place):
    its recorded seed (an evaluation's or bins file's: its run's) must be ``expected``; None
    accepts any, as for a recorded run."""
    found = meta.get("seed")
    if expected is not None and (type(found) is not int or found != expected):
        raise RunFileError(f"{path}: metadata field 'seed' is {shown(found)}, expected {expected} "
                           f"(the seed of the run asked for)")


def lineage(inputs, root=".") -> list[dict]:
    """The lineage nodes of `inputs` (paths relative to `root`), as a sidecar lists them."""
    walker = _Walker(Path(root).resolve())
    return [walker.node(str(p)) for p in inputs]


def check_seeds(inputs, expected: dict, root=".") -> None:
    """Every file of the lineage of `inputs` that `expected` names ({path: seed}) records that seed."""
    found = set()
    stack = lineage(inputs, root)
    while stack:
        node = stack.pop()
        if node["path"] in expected:
            found.add(node["path"])
            check_seed(node["path"], node, expected[node["path"]])
        stack.extend(node.get("inputs", ()))
    for path in sorted(set(expected) - found):
        raise ProvenanceError(f"{path}: expected seed {expected[path]}, but the file is not in the lineage of "
                              f"the inputs")


def build_record(figures, inputs, sidecar, *, params: dict, config_hash: str, pipeline_hash: str,
                 stage_hashes: dict | None = None, root=".", extra: dict | None = None) -> dict:
    """The sidecar content for `figures` drawn from `inputs` (paths relative to `root`)."""
    root = Path(root).resolve()
    walker = _Walker(root)
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "sidecar": str(sidecar),
        "figures": [{"path": str(f), "sha256": sha256_file(walker.resolve(str(f)))} for f in figures],
        "config_hash": config_hash,
        "pipeline_hash": pipeline_hash,
        "stage_hashes": dict(sorted((stage_hashes or {}).items())),
        "params": params,
        "packages": package_versions(),
        "inputs": [walker.node(str(p)) for p in inputs],
        **(extra or {}),
    }


def write_record(record: dict, path) -> None:
    with atomic_path(path, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")


# -- reading and verifying --------------------------------------------------------------------

@dataclass
class Problem:
    path: str
    what: str  # "changed", "missing", "stale", "mismatch", "unreadable"
    detail: str
    chain: tuple[str, ...]

    def line(self) -> str:
        via = f" (via {' <- '.join(self.chain)})" if self.chain else ""
        return f"{self.what}: {self.path}: {self.detail}{via}"


def load_record(path) -> tuple[dict, Path]:
    """Read a sidecar, given the sidecar itself or a figure; returns (record, sidecar path)."""
    path = Path(path)
    side = path if path.name.endswith(SUFFIX) else sidecar_path(path)
    if not side.is_file():
        raise ProvenanceError(f"{path}: no provenance sidecar {side.name} beside it")
    record = read_json(side, "sidecar")
    if not isinstance(record, dict) or record.get("schema") != SCHEMA:
        raise ProvenanceError(f"{side}: field 'schema' is {shown(record.get('schema')) if isinstance(record, dict) else None}, "
                              f"expected {SCHEMA!r}")
    if isinstance(record.get("schema_version"), bool) or record.get("schema_version") != SCHEMA_VERSION:
        raise ProvenanceError(f"{side}: field 'schema_version' is {shown(record.get('schema_version'))}, "
                              f"expected {SCHEMA_VERSION}")
    for key in ("figures", "inputs", "sidecar"):
        if key not in record:
            raise ProvenanceError(f"{side}: field '{key}' is missing")
    Shape(side).record(record)
    return record, side


def infer_root(record: dict, side: Path) -> Path:
    """The directory the sidecar's relative paths start from."""
    rel = Path(record["sidecar"])
    side = side.resolve()
    if rel.is_absolute():
        return Path("/")
    parts = rel.parts
    if side.parts[-len(parts):] == parts:
        return Path(*side.parts[: len(side.parts) - len(parts)]) if len(side.parts) > len(parts) else Path("/")
    return Path.cwd()


class _Disk:
    """The files as they are now: each hashed once, and the inputs each one records itself."""

    def __init__(self, root: Path):
        self.root = root
        self.sha: dict[str, str | None] = {}
        self.recorded: dict[str, tuple[dict | None, str | None]] = {}

    def full(self, path: str) -> Path:
        return Path(path) if Path(path).is_absolute() else self.root / path

    def current(self, path: str) -> str | None:
        if path not in self.sha:
            full = self.full(path)
            self.sha[path] = sha256_file(full) if full.is_file() else None
        return self.sha[path]

    def inputs(self, path: str) -> tuple[dict | None, str | None]:
        """({path: sha256} the file records, None) or (None, why it cannot be read)."""
        if path not in self.recorded:
            try:
                meta = file_metadata(self.full(path)) or {}
            except ProvenanceError as exc:
                self.recorded[path] = (None, str(exc))
                return self.recorded[path]
            inputs = meta.get("inputs") or {}
            if not isinstance(inputs, dict) or not all(is_path(p) and is_sha(s) for p, s in inputs.items()):
                self.recorded[path] = (None, f"metadata field 'inputs' is {shown(inputs)}, expected "
                                             f"{{path: sha256}}")
            else:
                self.recorded[path] = (inputs, None)
        return self.recorded[path]


def verify(record: dict, root: Path) -> tuple[list[Problem], dict]:
    """Re-hash every file, and follow the inputs each file on disk records; returns the problems
    and {path: status} for the tree. The sidecar alone vouches for nothing below its top level:
    every link is checked against the consumer's own metadata, so an edited sidecar cannot hide a
    swapped file."""
    disk = _Disk(Path(root))
    status: dict[str, str] = {}
    problems: list[Problem] = []

    def check(path, expected, chain):
        sha = disk.current(path)
        if sha is None:
            problems.append(Problem(path, "missing", "file not found", chain))
            status[path] = "MISSING"
        elif sha != expected:
            problems.append(Problem(path, "changed", f"sha256 {sha[:12]} on disk, {expected[:12]} when the figure "
                                                     f"was drawn", chain))
            status[path] = "CHANGED"
        else:
            status.setdefault(path, "ok")
        return sha == expected

    for fig in record["figures"]:
        check(fig["path"], fig["sha256"], ())

    seen_stale = set()

    def walk(node, chain):
        same = check(node["path"], node["sha256"], chain)
        rec = node.get("recorded_sha256")
        if rec is not None and rec != node["sha256"] and (node["path"], chain[:1]) not in seen_stale:
            seen_stale.add((node["path"], chain[:1]))
            problems.append(Problem(node["path"], "stale",
                                    f"sha256 {node['sha256'][:12]} when drawn, but {chain[0]} was computed "
                                    f"from {rec[:12]}", chain))
            status[node["path"]] = "STALE"
        children = node.get("inputs", [])
        recorded, _why = disk.inputs(node["path"]) if same else (None, None)
        if recorded is not None and sorted(recorded) != sorted(c["path"] for c in children):
            problems.append(Problem(node["path"], "mismatch",
                                    f"the file records {len(recorded)} input(s) {sorted(recorded)}, the sidecar "
                                    f"lists {sorted(c['path'] for c in children)}", chain))
            status[node["path"]] = "MISMATCH"
        for child in children:
            walk(child, (node["path"],) + chain)

    for node in record["inputs"]:
        walk(node, ())

    followed = set()

    def follow(path, chain):  # the chain as the files on disk record it
        if path in followed or disk.current(path) is None:
            return
        followed.add(path)
        if len(chain) > MAX_DEPTH:
            problems.append(Problem(path, "unreadable", f"lineage deeper than {MAX_DEPTH} levels (a cycle?)", chain))
            return
        recorded, why = disk.inputs(path)
        if recorded is None:
            problems.append(Problem(path, "unreadable", why.removeprefix(f"{disk.full(path)}: "), chain))
            return
        for p, sha in sorted(recorded.items()):
            now = disk.current(p)
            if now is None:
                problems.append(Problem(p, "missing", "file not found", (path,) + chain))
                status[p] = "MISSING"
            elif now != sha:
                problems.append(Problem(p, "stale", f"sha256 {now[:12]} on disk, but {path} records "
                                                     f"{sha[:12]} for it", (path,) + chain))
                status.setdefault(p, "STALE")
            follow(p, (path,) + chain)

    for node in record["inputs"]:
        follow(node["path"], ())
    changed = {p.path for p in problems if p.what in ("changed", "missing")}
    unique = {}
    for p in problems:  # one line per file and kind; a changed file's own consequences are implied
        if p.what in ("stale", "unreadable", "mismatch") and p.path in changed:
            continue
        unique.setdefault((p.path, p.what), p)
    return list(unique.values()), status


def _describe(node) -> str:
    bits = [node.get("kind") or node.get("schema") or Path(node["path"]).suffix.lstrip(".")]
    if node.get("task"):
        bits.append(f"task {node['task']}")
    if node.get("seed") is not None:
        bits.append(f"seed {node['seed']}")
    if node.get("backend") and node.get("backend") != "sim":
        bits.append(f"backend {node['backend']}")
    return ", ".join(str(b) for b in bits if b)


def format_tree(record: dict, status: dict) -> str:
    lines = []
    figs = ", ".join(f["path"] for f in record["figures"])
    lines.append(f"{figs}  [{status.get(record['figures'][0]['path'], '?')}]")
    lines.append(f"  config hash {record.get('config_hash')}, pipeline hash {record.get('pipeline_hash')}, "
                 f"reuse {record.get('packages', {}).get('reuse')}")

    def walk(node, prefix, last):
        branch = "\u2514\u2500 " if last else "\u251c\u2500 "
        lines.append(f"{prefix}{branch}{node['path']}  ({_describe(node)})  sha256 {node['sha256'][:12]}  "
                     f"[{status.get(node['path'], '?')}]")
        children = node.get("inputs", ())
        for i, child in enumerate(children):
            walk(child, prefix + ("   " if last else "\u2502  "), i == len(children) - 1)

    for i, node in enumerate(record["inputs"]):
        walk(node, "", i == len(record["inputs"]) - 1)
    return "\n".join(lines)


def check_file(path, root=None) -> tuple[str, list[Problem]]:
    """Tree text and problems for a figure or its sidecar."""
    record, side = load_record(path)
    root = Path(root) if root is not None else infer_root(record, side)
    problems, status = verify(record, root)
    return format_tree(record, status), problems

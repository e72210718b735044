"""Figure lineage: the `*.provenance.json` sidecar of each figure, and its verification.

A sidecar lists the figure files and every input file with its sha256, followed back through the
`inputs` {path: sha256} each Parquet file's `reuse` metadata records (evaluations -> runs -> bins
-> source runs), plus the parameters, config hash, code versions and package versions.
`verify` re-hashes every file on disk and names each one that changed since the figure was drawn
(or that had already changed when its consumer was computed).

Paths are stored as given to the workflow (relative to its working directory, the "root"); the
sidecar also stores its own relative path, so the root is found again if the tree moves. Nothing
in a sidecar depends on the time or the host, so a rerun gives the same bytes and a published
figure's lineage can be checked by hash alone.
"""

from __future__ import annotations

import json
import platform
import sys
from dataclasses import dataclass
from importlib import metadata as _metadata
from pathlib import Path

from .atomic import atomic_path
from .runfiles import sha256_file
from .errors import ReuseError

SCHEMA = "provenance"
SCHEMA_VERSION = 1
SUFFIX = ".provenance.json"
PACKAGES = ("numpy", "scipy", "pandas", "pyarrow", "pybullet", "matplotlib", "seaborn", "snakemake",
            "jsonschema", "PyYAML")


class ProvenanceError(ReuseError):
    pass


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
    from . import __version__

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
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ProvenanceError(f"{path}: not a readable JSON file ({exc})") from None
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
        if depth > 16:
            raise ProvenanceError(f"{path}: lineage deeper than 16 levels (a cycle?)")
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
    what: str  # "changed", "missing", "stale"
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
    try:
        record = json.loads(side.read_text())
    except json.JSONDecodeError as exc:
        raise ProvenanceError(f"{side}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(record, dict) or record.get("schema") != SCHEMA:
        raise ProvenanceError(f"{side}: field 'schema' is {record.get('schema') if isinstance(record, dict) else None!r}, "
                              f"expected {SCHEMA!r}")
    if isinstance(record.get("schema_version"), bool) or record.get("schema_version") != SCHEMA_VERSION:
        raise ProvenanceError(f"{side}: field 'schema_version' is {record.get('schema_version')!r}, "
                              f"expected {SCHEMA_VERSION}")
    for key in ("figures", "inputs", "sidecar"):
        if key not in record:
            raise ProvenanceError(f"{side}: field '{key}' is missing")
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


def verify(record: dict, root: Path) -> tuple[list[Problem], dict]:
    """Re-hash every file; returns the problems and {path: status} for the tree."""
    root = Path(root)
    now: dict[str, str | None] = {}
    status: dict[str, str] = {}
    problems: list[Problem] = []

    def current(path):
        if path not in now:
            full = Path(path) if Path(path).is_absolute() else root / path
            now[path] = sha256_file(full) if full.is_file() else None
        return now[path]

    def check(path, expected, chain, what="changed"):
        sha = current(path)
        if sha is None:
            problems.append(Problem(path, "missing", "file not found", chain))
            status[path] = "MISSING"
        elif sha != expected:
            problems.append(Problem(path, what, f"sha256 {sha[:12]} on disk, {expected[:12]} when the figure "
                                               f"was drawn", chain))
            status[path] = "CHANGED"
        else:
            status.setdefault(path, "ok")

    for fig in record["figures"]:
        check(fig["path"], fig["sha256"], ())

    seen_stale = set()

    def walk(node, chain):
        check(node["path"], node["sha256"], chain)
        rec = node.get("recorded_sha256")
        if rec is not None and rec != node["sha256"] and (node["path"], chain[:1]) not in seen_stale:
            seen_stale.add((node["path"], chain[:1]))
            problems.append(Problem(node["path"], "stale",
                                    f"sha256 {node['sha256'][:12]} when drawn, but {chain[0]} was computed "
                                    f"from {rec[:12]}", chain))
            status[node["path"]] = "STALE"
        for child in node.get("inputs", ()):
            walk(child, (node["path"],) + chain)

    for node in record["inputs"]:
        walk(node, ())
    unique = {}
    for p in problems:  # one line per file and kind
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

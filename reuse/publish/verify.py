"""Checking a published crate: every sha256 and size its metadata records against the member
bytes, each figure's sidecar against the crate (and, where the crate holds the run files, the
chain they record, as `reuse provenance FIGURE` follows it), and with `data` the same against the
run files on disk. One line per file named, whatever number of checks it fails."""

from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path, PurePosixPath

from ..store.provenance import SUFFIX, file_metadata, load_record, verify
from ..store.runfiles import sha256_file
from ..store.sidecar import ProvenanceError, is_sha, read_json, shown
from .build import ENVIRONMENT, METADATA


def _extract(crate: Path, dest: Path) -> list[str]:
    try:
        zf = zipfile.ZipFile(crate)
    except (OSError, zipfile.BadZipFile) as exc:
        raise ProvenanceError(f"{crate}: not a readable zip file ({exc})") from None
    with zf:
        names = zf.namelist()
        for name in names:
            p = PurePosixPath(name)
            if p.is_absolute() or ".." in p.parts or names.count(name) > 1:
                raise ProvenanceError(f"{crate}: member {name!r} is not a plain relative file name, "
                                      f"expected one of a crate's files")
        if METADATA not in names:
            raise ProvenanceError(f"{crate}: no {METADATA} member, expected an RO-Crate")
        try:
            zf.extractall(dest)
        except (OSError, zipfile.BadZipFile, EOFError) as exc:  # a CRC error is a changed member too
            raise ProvenanceError(f"{crate}: a member cannot be read ({exc})") from None
    return [n for n in names if not n.endswith("/")]  # folder entries hold no bytes


def _entities(crate: Path, dest: Path) -> dict[str, dict]:
    try:
        data = read_json(dest / METADATA, "RO-Crate metadata")
    except ProvenanceError as exc:
        raise ProvenanceError(f"{crate}: {METADATA}{str(exc).removeprefix(str(dest / METADATA))}") from None
    graph = data.get("@graph") if isinstance(data, dict) else None
    if not isinstance(graph, list) or not all(isinstance(e, dict) and isinstance(e.get("@id"), str) for e in graph):
        raise ProvenanceError(f"{crate}: {METADATA} field '@graph' is {shown(graph)}, expected a list of "
                              f"entities each with a string '@id'")
    return {e["@id"]: e for e in graph}


def _walk(nodes):
    for node in nodes:
        yield node
        yield from _walk(node.get("inputs", ()))


def check_crate(crate, data=None) -> tuple[int, list[str]]:
    """(files checked, problem lines) for a crate; `data` is the folder the run's recorded paths
    start from (the workflow's working directory)."""
    crate = Path(crate)
    problems: dict[str, str] = {}

    def problem(path, line):
        problems.setdefault(path, line)

    with tempfile.TemporaryDirectory() as tmp:
        dest = Path(tmp)
        names = set(_extract(crate, dest))
        entities = _entities(crate, dest)
        recorded: dict[str, str] = {}  # recorded path -> sha256 the crate records
        for ident, e in sorted(entities.items()):
            if "sha256" not in e:
                continue
            sha = e["sha256"]
            if not is_sha(sha):
                raise ProvenanceError(f"{crate}: entity {ident!r} field 'sha256' is {shown(sha)}, expected 64 hex digits")
            path = e.get("alternateName") if ident.startswith("#") else ident
            if not isinstance(path, str):
                raise ProvenanceError(f"{crate}: entity {ident!r} field 'alternateName' is {shown(path)}, "
                                      f"expected the file's recorded path")
            recorded[path] = sha
            if ident.startswith("#"):
                continue
            if ident not in names:
                problem(path, f"missing: {path}: recorded in {METADATA}, not in the crate")
                continue
            now = sha256_file(dest / ident)
            if now != sha:
                problem(path, f"changed: {path}: sha256 {now[:12]} in the crate, {sha[:12]} recorded in {METADATA}")
            elif str((dest / ident).stat().st_size) != str(e.get("contentSize")):
                problem(path, f"changed: {path}: size {(dest / ident).stat().st_size} in the crate, "
                              f"{shown(e.get('contentSize'))} recorded in {METADATA}")
        for name in sorted(names - set(recorded) - {METADATA}):
            problem(name, f"unlisted: {name}: in the crate, not recorded in {METADATA}")

        def check_sidecars(root: Path, where: str, missing_ok):
            for side in sorted(p for p in names if p.endswith(SUFFIX)):
                try:
                    record, _ = load_record(dest / side)
                except ProvenanceError as exc:
                    problem(side, f"unreadable: {side}: {str(exc).removeprefix(str(dest / side) + ': ')}")
                    continue
                found, _ = verify(record, root)
                for p in found:
                    if p.what == "missing" and missing_ok(p.path):
                        continue
                    problem(p.path, f"{p.line()} ({where})")
                if root == dest:  # the files left out: the sidecar's hash against the crate's
                    for node in [*record["figures"], *_walk(record["inputs"])]:
                        sha = recorded.get(node["path"])
                        if sha is None:
                            problem(node["path"], f"missing: {node['path']}: in the lineage of {side}, "
                                                  f"not in {METADATA}")
                        elif sha != node["sha256"]:
                            problem(node["path"], f"changed: {node['path']}: {side} records sha256 "
                                                  f"{node['sha256'][:12]}, {METADATA} {sha[:12]}")

        included = {p for p in recorded if p in names}
        check_sidecars(dest, "in the crate", lambda p: p in recorded and p not in included)
        for path in sorted(included):  # a member's own recorded inputs, left out of the crate or not
            try:
                meta = file_metadata(dest / path) if path.endswith((".parquet", ".json")) else None
            except ProvenanceError as exc:
                problem(path, f"unreadable: {path}: {str(exc).removeprefix(str(dest / path) + ': ')}")
                continue
            inputs = meta.get("inputs") if isinstance(meta, dict) else None
            for p, sha in sorted(inputs.items()) if isinstance(inputs, dict) else ():
                if p in recorded and recorded[p] != sha:
                    problem(p, f"stale: {p}: {path} records sha256 {str(sha)[:12]}, {METADATA} {recorded[p][:12]}")
        if data is not None:
            root = Path(data)
            if not root.is_dir():
                raise ProvenanceError(f"{root}: not a folder, expected the run's working directory (--data)")
            for path, sha in sorted(recorded.items()):
                full = root / path
                if full.is_file() and not path.startswith("workflow/") and path not in ("Snakefile", ENVIRONMENT):
                    now = sha256_file(full)
                    if now != sha:
                        problem(path, f"changed: {path}: sha256 {now[:12]} on disk ({root}), {sha[:12]} in the crate")
            check_sidecars(root, f"on disk in {root}", lambda p: False)
    return len(recorded), list(problems.values())


def report(crate, data=None) -> int:
    """`reuse provenance --crate`: 0 and a summary when every hash holds, else 2 and one line
    per file named (stderr)."""
    import sys

    checked, problems = check_crate(crate, data)
    for line in problems:
        print(line, file=sys.stderr)
    if problems:
        return 2
    where = f" and the run files in {data}" if data is not None else ""
    print(f"{crate}: all {checked} hashes verified against its members{where}")
    return 0

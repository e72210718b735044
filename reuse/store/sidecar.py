"""A provenance sidecar read defensively: bounded in size and depth, its structure checked
field by field before any of it is used, so a malformed or hostile sidecar is one line naming
the field, never a traceback."""

from __future__ import annotations

import json
import re
from pathlib import Path

from ..errors import ReuseError
from ..files.safefile import open_regular

MAX_DEPTH = 16  # levels of inputs below a figure: evaluation, run, bins, source run, tasks file, ...
MAX_JSON_BYTES = 64 << 20  # a sidecar (or a JSON input) larger than this is refused unread
_SHA256 = re.compile(r"[0-9a-f]{64}")


class ProvenanceError(ReuseError):
    pass


def read_json(path: Path, what: str):
    """A JSON file of at most MAX_JSON_BYTES, every failure one ProvenanceError line; a FIFO or
    a device is refused before any read, so it cannot block the check."""
    try:
        with open_regular(path, f"the {what}", ProvenanceError) as fh:
            data = fh.read(MAX_JSON_BYTES + 1)
    except OSError as exc:
        raise ProvenanceError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_JSON_BYTES:
        raise ProvenanceError(f"{path}: larger than {MAX_JSON_BYTES} bytes, expected a {what} of at most that")
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ProvenanceError(f"{path}: byte {exc.start} is not UTF-8, expected a UTF-8 JSON {what}") from None
    except json.JSONDecodeError as exc:
        raise ProvenanceError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    except RecursionError:
        raise ProvenanceError(f"{path}: JSON nested too deeply, expected a {what} of at most "
                              f"{MAX_DEPTH} levels of inputs") from None
    except ValueError as exc:  # e.g. an integer of too many digits
        raise ProvenanceError(f"{path}: not valid JSON ({str(exc).splitlines()[0]})") from None


def shown(value) -> str:
    """A value for an error line: short, one line, never recursive."""
    if isinstance(value, dict):
        return f"an object of {len(value)} key(s)"
    if isinstance(value, list):
        return f"a list of {len(value)} item(s)"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def is_sha(value) -> bool:
    return isinstance(value, str) and _SHA256.fullmatch(value) is not None


def is_path(value) -> bool:
    return isinstance(value, str) and 0 < len(value) <= 4096 and "\0" not in value


class Shape:
    """The sidecar's structure, checked before any of it is used: one line naming the field."""

    def __init__(self, side: Path):
        self.side = side

    def bad(self, field: str, value, expected: str):
        raise ProvenanceError(f"{self.side}: field '{field}' is {shown(value)}, expected {expected}")

    def entry(self, value, field: str) -> None:
        if not isinstance(value, dict):
            self.bad(field, value, "an object with 'path' and 'sha256'")
        for key, ok, expected in (("path", is_path, "a file path"), ("sha256", is_sha, "64 hex digits")):
            if key not in value:
                raise ProvenanceError(f"{self.side}: field '{field}.{key}' is missing, expected {expected}")
            if not ok(value[key]):
                self.bad(f"{field}.{key}", value[key], expected)

    def entries(self, value, field: str) -> list:
        if not isinstance(value, list) or not value:
            self.bad(field, value, "a non-empty list of files (a figure with no inputs is not verified)"
                     if field == "inputs" else "a non-empty list of files")
        return value

    def node(self, value, field: str, depth: int) -> None:
        if depth > MAX_DEPTH:
            raise ProvenanceError(f"{self.side}: field '{field}' is {depth} levels of inputs deep, expected at "
                                  f"most {MAX_DEPTH}")
        self.entry(value, field)
        if value.get("recorded_sha256") is not None and not is_sha(value["recorded_sha256"]):
            self.bad(f"{field}.recorded_sha256", value["recorded_sha256"], "64 hex digits")
        if "inputs" in value:
            for i, child in enumerate(self.entries(value["inputs"], f"{field}.inputs")):
                self.node(child, f"{field}.inputs[{i}]", depth + 1)

    def record(self, record: dict) -> None:
        for i, fig in enumerate(self.entries(record["figures"], "figures")):
            self.entry(fig, f"figures[{i}]")
        for i, node in enumerate(self.entries(record["inputs"], "inputs")):
            self.node(node, f"inputs[{i}]", 0)
        if not is_path(record["sidecar"]):
            self.bad("sidecar", record["sidecar"], "the sidecar's own path")
        if not isinstance(record.get("packages", {}), dict):
            self.bad("packages", record["packages"], "an object of package versions")

"""Checksummed Parquet: every file this package writes, and how it is read back.

Each data page carries a CRC-32 (Parquet page checksums), verified on every read, so a flipped
bit in the data is an error instead of a value. The footer has no checksum of its own, so the
column names written are stored (key `reuse.columns`) with the sha256 of them and of the `reuse`
metadata JSON (key `reuse.sha256`), and checked too: a flipped bit can neither change a
parameter nor rename a column. (Columns removed on purpose are left to the readers, which name
the missing column.)
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import platform
import datetime as _dt
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..files.atomic import atomic_path
from ..errors import OutputError, RunFileError
from ..files.safefile import open_regular, size_text

METADATA_KEY = b"reuse"
COLUMNS_KEY = b"reuse.columns"
DIGEST_KEY = b"reuse.sha256"
# The `reuse` metadata is read whole into one JSON object: a bound on what a reader takes and a
# writer writes, under pyarrow's own 100 MB limit on a footer string.
METADATA_MAX_BYTES = 64 * 2**20

log = logging.getLogger(__name__)


class _WithheldPandas:
    """An import hook that makes `import pandas` fail (see `forgo_pandas`)."""

    def find_spec(self, name, path=None, target=None):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("pandas withheld from pyarrow's first probe")
        return None


def forgo_pandas() -> None:
    """Let pyarrow find no pandas on its first use in this process.

    On first use pyarrow imports pandas, only to recognise pandas inputs; that costs about
    0.3 s, a large share of a short stage's process, and the stages pass only numpy arrays and
    pyarrow types. The bytes written are the same. A later call that needs pandas
    (`to_pandas`, `from_pandas`) imports it then; `pa.table(frame)` would not recognise a frame."""
    import sys

    if "pandas" in sys.modules:
        return
    hook = _WithheldPandas()
    sys.meta_path.insert(0, hook)
    try:
        pa.array([0.0])  # pyarrow's probe for pandas runs once per process
    finally:
        sys.meta_path.remove(hook)


def _digest(raw: bytes, columns: bytes) -> bytes:
    return hashlib.sha256(raw + b"\n" + columns).hexdigest().encode()


def write_table(table: pa.Table, meta: dict, path, sort_keys: bool = True) -> Path:
    """Write `table` with `meta` under the `reuse` key, atomically, with page checksums."""
    raw = json.dumps(meta, sort_keys=sort_keys).encode()
    if len(raw) > METADATA_MAX_BYTES:
        raise OutputError(f"{path}: metadata 'reuse' would be {size_text(len(raw))}, more than the "
                          f"{size_text(METADATA_MAX_BYTES)} a reader takes")
    columns = json.dumps(table.column_names).encode()
    table = table.replace_schema_metadata({METADATA_KEY: raw, COLUMNS_KEY: columns,
                                           DIGEST_KEY: _digest(raw, columns)})
    path = Path(path)
    with atomic_path(path, suffix=".parquet.tmp") as tmp:
        pq.write_table(table, tmp, write_page_checksum=True)
    # when and where go to the log, never into the file: the same run gives the same bytes
    log.info("wrote %s (%s UTC, host %s)", path, _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S"),
             platform.node())
    return path


@contextlib.contextmanager
def _reading(path: Path):
    """Turn what pyarrow raises on a bad file into one line naming the file."""
    try:
        yield
    except UnicodeDecodeError:
        raise RunFileError(f"{path}: a column name is not valid UTF-8 (the file is corrupt; recompute it)") from None
    except FileNotFoundError:
        raise RunFileError(f"{path}: no such file") from None
    except RecursionError:
        raise RunFileError(f"{path}: metadata is nested too deeply to read (the file is corrupt; recompute it)") \
            from None
    except (OSError, pa.ArrowException) as exc:
        text = str(exc)
        if "checksum" in text.lower() or "crc" in text.lower():
            raise RunFileError(f"{path}: a data page fails its checksum (the file is corrupt; "
                               f"recompute it)") from None
        raise RunFileError(f"{path}: not a readable Parquet file ({text.splitlines()[0] if text else exc!r})") \
            from None


def read_table(path) -> tuple[pa.Table, bytes | None]:
    """The table (every page checksum verified) and its raw `reuse` metadata (digest verified)."""
    path = Path(path)
    with _reading(path), _open(path) as fh:
        # ParquetFile, not pq.read_table: that one goes through pyarrow.dataset, whose import
        # costs about 60 ms, most of a short stage's read
        with pq.ParquetFile(fh, page_checksum_verification=True) as parquet:
            table = parquet.read()
        names = table.column_names
        return table, _verified(path, table.schema.metadata or {}, names)


def _open(path: Path):
    """The file object pyarrow reads: a regular file only (a FIFO would block it for ever), and
    any file name, UTF-8 or not."""
    if not os.path.lexists(path):
        raise RunFileError(f"{path}: no such file")
    return open_regular(path, "the Parquet file", RunFileError)


def row_count(path) -> int:
    """The number of rows, from the footer alone."""
    path = Path(path)
    with _reading(path), _open(path) as fh:
        return pq.ParquetFile(fh).metadata.num_rows


def read_json_table(path, expected: str) -> tuple[pa.Table, dict]:
    """The table and its `reuse` metadata as a JSON object; `expected` says what file it should be."""
    table, raw = read_table(path)
    if raw is None:
        raise RunFileError(f"{path}: metadata key 'reuse' is missing, expected {expected}")
    try:
        meta = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise RunFileError(f"{path}: metadata 'reuse' is not valid JSON") from None
    except RecursionError:
        raise RunFileError(f"{path}: metadata 'reuse' is nested too deeply, expected a JSON object of a few "
                           f"levels") from None
    if not isinstance(meta, dict):
        raise RunFileError(f"{path}: metadata 'reuse' must be a JSON object")
    return table, meta


def read_metadata(path) -> bytes | None:
    """Only the raw `reuse` metadata (digest verified), without reading any page."""
    path = Path(path)
    with _reading(path), _open(path) as fh:
        schema = pq.read_schema(fh)
        names = schema.names
        return _verified(path, schema.metadata or {}, names)


def _verified(path, md: dict, names) -> bytes | None:
    seen: set = set()
    twice = next((n for n in names if n in seen or seen.add(n)), None)
    if twice is not None:
        raise RunFileError(f"{path}: column '{twice}' appears more than once, expected each column once")
    raw, columns, digest = md.get(METADATA_KEY), md.get(COLUMNS_KEY), md.get(DIGEST_KEY)
    if raw is not None and len(raw) > METADATA_MAX_BYTES:
        raise RunFileError(f"{path}: metadata 'reuse' is {size_text(len(raw))}, expected at most "
                           f"{size_text(METADATA_MAX_BYTES)}")
    if raw is None or columns is None or digest is None:
        return raw  # not written here (or edited by hand): the readers check what they need
    if _digest(raw, columns) != digest:
        raise RunFileError(f"{path}: metadata 'reuse' fails its sha256 'reuse.sha256' (the file is corrupt; "
                           f"recompute it)")
    try:
        written = json.loads(columns)
    except (ValueError, RecursionError):
        written = None
    if not isinstance(written, list):
        raise RunFileError(f"{path}: metadata 'reuse.columns' is not a JSON list of names (the file is corrupt; "
                           f"recompute it)")
    extra = [n for n in names if n not in written]
    if extra:
        raise RunFileError(f"{path}: column '{extra[0]}' is not one the file was written with "
                           f"(the file is corrupt; recompute it)")
    return raw

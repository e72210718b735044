"""Compare the Parquet data of two output trees: `python -m tests.compare_outputs OLD NEW`.

A change that must not change results (a refactor) leaves every table's data equal. Metadata
(creation times, code versions, input hashes) is ignored, and so are columns NEW adds under
an ignored prefix (default `pred_`, the model's recorded predictions). Exit status 1 and one
line per difference otherwise."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pyarrow.parquet as pq


def parquet_files(root: Path) -> dict[str, Path]:
    """Every Parquet file under root, by relative path (logs and hidden temp files left out)."""
    return {str(p.relative_to(root)): p for p in sorted(root.rglob("*.parquet"))
            if "logs" not in p.relative_to(root).parts and not p.name.startswith(".")}


def table_data(path: Path, ignore_prefixes=()):
    table = pq.read_table(path).replace_schema_metadata(None)
    keep = [c for c in table.column_names if not c.startswith(tuple(ignore_prefixes))]
    return table.select(keep)


def compare_trees(old: Path, new: Path, ignore_prefixes=("pred_",)) -> list[str]:
    """The differences, one line each; empty when every table's data is equal."""
    a, b = parquet_files(Path(old)), parquet_files(Path(new))
    problems = [f"only in {old}: {p}" for p in sorted(set(a) - set(b))]
    problems += [f"only in {new}: {p}" for p in sorted(set(b) - set(a))]
    for rel in sorted(set(a) & set(b)):
        ta, tb = table_data(a[rel]), table_data(b[rel], ignore_prefixes)
        if ta.column_names != tb.column_names:
            problems.append(f"{rel}: columns {ta.column_names} != {tb.column_names}")
        elif ta.num_rows != tb.num_rows:
            problems.append(f"{rel}: {ta.num_rows} rows != {tb.num_rows}")
        else:
            differ = [c for c in ta.column_names if not ta.column(c).equals(tb.column(c))]
            if differ:
                problems.append(f"{rel}: data differs in columns {differ}")
    return problems


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old", type=Path, help="output tree before the change (e.g. a data/ folder)")
    p.add_argument("new", type=Path, help="output tree after the change")
    p.add_argument("--ignore-prefix", action="append", default=None,
                   help="column prefix of NEW to ignore (default pred_; repeatable)")
    args = p.parse_args(argv)
    prefixes = tuple(args.ignore_prefix) if args.ignore_prefix else ("pred_",)
    problems = compare_trees(args.old, args.new, prefixes)
    for line in problems:
        print(line)
    n = len(parquet_files(args.old))
    print(f"{n} Parquet files compared: {'identical data' if not problems else f'{len(problems)} differences'}")
    return 1 if problems or n == 0 else 0


if __name__ == "__main__":
    sys.exit(main())

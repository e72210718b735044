"""`reuse provenance FILE`: print a figure's lineage tree and verify every hash on disk."""

from __future__ import annotations

import json
import sys


def register(sub):
    p = sub.add_parser(
        "provenance", help="print a figure's lineage and verify every input's sha256",
        description="Read the *.provenance.json sidecar of a figure (give the figure or the sidecar), "
                    "print its lineage (evaluations -> runs -> bins -> source runs) as a tree and "
                    "re-hash every file, following the inputs each file on disk records itself. Exit 0 "
                    "when all match; 1 when an input changed, is missing, does not match what its "
                    "consumer records or was already stale when the figure was drawn (each is named); "
                    "2 on a malformed sidecar. With --crate, check a published run crate instead "
                    "(snakemake publish): exit 2 naming each file that fails.")
    p.add_argument("file", metavar="FILE", nargs="?", help="a figure (PNG/SVG) or its .provenance.json sidecar")
    p.add_argument("--root", default=None,
                   help="directory the recorded relative paths start from (default: found from the sidecar's "
                        "own recorded path)")
    p.add_argument("--json", action="store_true", help="print the problems as JSON instead of the tree")
    p.add_argument("--crate", metavar="CRATE", default=None,
                   help="a *.crate.zip: check every sha256 it records against its members and each figure's "
                        "lineage against the crate")
    p.add_argument("--data", metavar="DIR", default=None,
                   help="with --crate: also against the run files in DIR (the workflow's working directory), "
                        "following each figure's chain there")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..errors import CommandError
    from ..store.provenance import check_file

    if args.crate is not None or args.data is not None:
        if args.crate is None or args.file is not None:
            raise CommandError("--crate CRATE: give a crate instead of FILE (--data needs --crate)")
        from ..publish.verify import report

        return report(args.crate, args.data)
    if args.file is None:
        raise CommandError("FILE: missing, expected a figure, its sidecar, or --crate CRATE")

    tree, problems = check_file(args.file, args.root)
    if args.json:
        print(json.dumps([p.__dict__ for p in problems], indent=1, default=list))
    else:
        print(tree)
        if problems:
            print(f"\n{len(problems)} input(s) changed, missing or not the ones their consumers record:",
                  file=sys.stderr)
            for p in problems:
                print(f"  {p.line()}", file=sys.stderr)
        else:
            print("\nall hashes verified")
    return 1 if problems else 0

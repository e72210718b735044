"""`reuse` command line: one subcommand module per stage, each with `register(subparsers)`."""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__, profiling
from ..errors import ReuseError

SUBCOMMAND_MODULES = ("episode", "learning", "hardware", "provenance", "results")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: one line, exit 2
        self.exit(2, f"error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="reuse", description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--version", action="version", version=f"reuse {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":  # that stage is not part of this install
                continue
            raise
        module.register(sub)
    return parser


def main(argv=None) -> int:
    profiling.start()  # opt-in CPU accounting (REUSE_PROFILE_DIR); a no-op otherwise
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ReuseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, or a signal a command turned into one (hardware: SIGTERM)
        print(f"interrupted ({exc})" if str(exc) else "interrupted", file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)  # the shell's status for death by that signal: 130 for SIGINT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

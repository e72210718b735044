"""`reuse results`: assemble docs/results.md from the workflow's per-config Markdown fragments."""

from __future__ import annotations


def _section(text: str):
    import argparse

    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"'{text}' is not NAME=FRAGMENT (e.g. default=data/plots/results.md)")
    return name, path


def register(sub):
    from ..plots.results import INTRO, SECTIONS

    default = " ".join(f"{n}={p}" for n, p in SECTIONS)
    p = sub.add_parser(
        "results", help="assemble docs/results.md from the workflow's results fragments",
        description="Each NAME=FRAGMENT becomes a '## NAME' section of the page; the images a fragment links "
                    "are copied to <page folder>/results/NAME/. A missing fragment becomes a section saying "
                    f"so. Default sections: {default}.")
    p.add_argument("sections", nargs="*", type=_section, metavar="NAME=FRAGMENT",
                   help="sections in order (default: the default and hardware-analogue configs)")
    p.add_argument("--out", required=True, help="the page to write, e.g. docs/results.md")
    p.add_argument("--intro", default=INTRO, help=f"hand-written text after the title (default {INTRO})")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..plots.results import SECTIONS, assemble

    assemble(args.sections or SECTIONS, args.out, intro=args.intro)
    print(f"written {args.out}")
    return 0

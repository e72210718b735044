"""`reuse results`: assemble docs/results.md from the workflow's per-config Markdown fragments."""

from __future__ import annotations

# The sections of docs/results.md, in order: a name, the config files of its workflow and the
# fragment's name there (<output_dir>/plots/<fragment>.md). Another experiment adds its entry
# here, e.g. ("learners", ("config/config.yaml",), "learners_results"), and its target to COMMAND.
SECTIONS = (
    ("default", ("config/config.yaml",), "results"),
    ("hardware-analogue", ("config/config.yaml", "config/hardware-analogue.yaml"), "results"),
    ("learners", ("config/config.yaml",), "learners_results"),
    ("abandon", ("config/config.yaml",), "abandon_results"),
)


def _section(text: str):
    import argparse

    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"'{text}' is not NAME=FRAGMENT (e.g. default=data/plots/results.md)")
    return name, path


def fragment_of(files, fragment="results") -> str:
    """The results fragment the workflow writes for these config files (under its output_dir)."""
    from ..workflow import config as wfconfig
    from ..workflow.layout import Layout

    cfg, _ = wfconfig.load(list(files))
    return Layout(cfg["output_dir"]).plot(fragment, "md")


def register(sub):
    # Nothing from reuse.plots here: every stage's process builds this parser, and the plotting
    # stack (matplotlib, pandas, scipy.stats) costs about 1.7 s to import.
    default = "; ".join(f"{n}: {' + '.join(files)}" for n, files, _ in SECTIONS)
    p = sub.add_parser(
        "results", help="assemble docs/results.md from the workflow's results fragments",
        description="Each NAME=FRAGMENT becomes a '## NAME' section of the page; the images a fragment links "
                    "are copied to <page folder>/results/NAME/. A missing fragment becomes a section saying "
                    f"so. Without arguments, the sections of these configs' workflows: {default}.")
    p.add_argument("sections", nargs="*", type=_section, metavar="NAME=FRAGMENT",
                   help="sections in order (default: the default and hardware-analogue configs)")
    p.add_argument("--out", required=True, help="the page to write, e.g. docs/results.md")
    p.add_argument("--intro", help="hand-written text after the title (default: reuse.plots.results.INTRO, the page's introduction)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..plots.results import INTRO, assemble

    sections = args.sections or [(name, fragment_of(files, fragment)) for name, files, fragment in SECTIONS]
    assemble(sections, args.out, intro=args.intro or INTRO)
    print(f"written {args.out}")
    return 0

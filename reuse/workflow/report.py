"""What `snakemake --report` needs to say about the run it shows: refuse a config whose figures are
missing or were drawn under another config, and note on the landing page a run smaller than the
paper's. The figures' sidecars record the config hash of their rule's params, so the check
compares each with what the current config gives, without a file of its own."""

from __future__ import annotations

import json
from pathlib import Path

from . import config as wfconfig

REPORT_FLAGS = ("--report", "--reporter")


def building_report(argv) -> bool:
    """Whether this Snakemake invocation builds a report (`--report [FILE]`, `--reporter NAME`)."""
    return any(a in REPORT_FLAGS or a.startswith(tuple(f + "=" for f in REPORT_FLAGS)) for a in argv)


def describe_configs(files, overrides: dict) -> str:
    """The config as the user gave it: its files in order, then any `--config`."""
    text = " ".join(wfconfig._display(f) for f in files) or "no config file"
    return text + (" --config " + " ".join(sorted(overrides)) if overrides else "")


def mismatch(expected: dict, workdir, configs: str) -> str | None:
    """The first figure whose sidecar is missing or records another config hash, as one line;
    `expected` maps each sidecar path to the config hash of its rule."""
    hint = f"build the report with the run's own --configfile (this one is {configs})"
    for side, want in expected.items():
        path = Path(workdir) / side
        try:
            got = json.loads(path.read_text(encoding="utf-8")).get("config_hash")
        except FileNotFoundError:
            return f"{side} is missing: this config has no finished run; run `snakemake -j2 all` with it first, or {hint}"
        except (OSError, UnicodeDecodeError, ValueError, AttributeError):
            return f"{side}: not a readable provenance sidecar; rerun `snakemake -j2 all` with this config"
        if got != want:
            return (f"{side} was drawn under another config (config hash {got}, this config gives {want}); {hint}")
    return None


def paper_scale() -> tuple[int, int]:
    """The paper's repetitions and interactions: the schema's defaults."""
    props = wfconfig.schema()["properties"]
    return int(props["repetitions"]["default"]), int(props["interactions"]["default"])


def banner(cfg: dict, configs: str) -> list[str]:
    """The landing page's notes: which config the report shows, and whether it is smaller than the paper's."""
    notes = [f"Built from {configs}; outputs under {cfg['output_dir']}/."]
    reps, n = paper_scale()
    if cfg["repetitions"] < reps or cfg["interactions"] < n:
        notes.append(f"A run smaller than the paper's: {cfg['repetitions']} repetitions of {cfg['interactions']} "
                     f"interactions, against the paper's {reps} of {n}. Its figures and claims are a quick "
                     "look, not a reproduction.")
    return notes


def check_or_exit(cfg: dict, figure_rules, files, overrides: dict) -> list[str]:
    """In the Snakefile, for `--report`: stop with one line when the figures are not this config's
    (each rule's `provenance` output and `config_hash` param); else the landing page's notes."""
    configs = describe_configs(files, overrides)
    problem = mismatch({r.output.provenance: r.params.config_hash for r in figure_rules}, ".", configs)
    if problem:
        raise SystemExit(f"report error: {problem}")
    return banner(cfg, configs)

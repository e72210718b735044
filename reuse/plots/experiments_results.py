"""The results fragments of the two experiments after the paper's discussion (docs/results.md).

Each fragment is what `reuse results` assembles into a `## name` section (reuse.plots.results):
Markdown with headings from `###`, images linked relative to the fragment's folder. Every
sentence is computed from the claims table, so the prose cannot drift from the numbers.
"""

from __future__ import annotations

from .data import pair_title
from .experiments import ABANDONING, REUSE, abandon_markdown, learner_markdown

LEARNERS_COMMAND = "snakemake -j2 learners"
ABANDON_COMMAND = "snakemake -j2 abandon"


def _list(items) -> str:
    items = list(items)
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + " and " + items[-1]


def learners_fragment(claims: dict, repetitions: int, n: int, figure: str = "learners.png") -> str:
    t0, t1 = claims["window"]
    learners, pairs = claims["learners"], [v["pair"] for v in claims["verdicts"]]
    lines = ["### What was run", "", "```", LEARNERS_COMMAND, "```", "",
             f"The pairs {_list(pair_title(p) for p in pairs)}, each with reuse (REUSE) and without (EXPLORE "
             f"on the target), under the learners {_list(learners)}: n = {n} interactions, {repetitions} "
             "repetitions per run. Everything else is the main experiment's config; the runs of the main "
             "learner are the main experiment's own files.", "",
             "### Figure", "", f"![e(t) with and without reuse, per pair and learner]({figure})", "",
             "*Median e(t) over repetitions and the inter-quartile band, one panel per pair and learner.*", "",
             "### Table", "", learner_markdown(claims), "### What it shows", ""]
    for learner in learners:
        rows = [r for r in claims["rows"] if r["learner"] == learner]
        cut = [pair_title(r["pair"]) for r in rows if r["reuse_cuts_early_error"]]
        not_cut = [pair_title(r["pair"]) for r in rows if not r["reuse_cuts_early_error"]]
        text = f"- Under **{learner}**, reuse cuts the early error (t in [{t0}, {t1}]) "
        text += f"on {_list(cut)}" if cut else "on no pair"
        text += f"; it does not on {_list(not_cut)}." if not_cut else "."
        lines.append(text)
    every = [pair_title(v["pair"]) for v in claims["verdicts"] if v["under_every_learner"]]
    lines += ["", (f"Reuse cuts the early error under every learner on {_list(every)}." if every else
                   "On no pair does reuse cut the early error under every learner."), ""]
    return "\n".join(lines)


def abandon_fragment(claims: dict, repetitions: int, figure: str = "abandon.png") -> str:
    rows = claims["rows"]
    lines = ["### What was run", "", "```", ABANDON_COMMAND, "```", "",
             f"The pairs {_list(pair_title(r['pair']) + ' (' + r['kind'] + ')' for r in rows)}, each without "
             "reuse (EXPLORE on the target), with plain reuse, and with abandoning reuse (`reuse.abandon`: "
             "reuse babbling stops for the rest of the run when too few of the first reused commands "
             f"touched the object), n = {claims['n']}, {repetitions} repetitions.", "",
             "### Figure", "", f"![e(t) without, with plain and with abandoning reuse]({figure})", "",
             "*Median e(t) over repetitions and the inter-quartile band; ticks: where each abandoning run "
             "stopped reusing.*", "", "### Table", "", abandon_markdown(claims), "### What it shows", ""]
    for r in rows:
        title, stop = pair_title(r["pair"]), r["stop"]
        reach = (f"{r['source_salient_commands_reaching_target']} of the source's "
                 f"{r['source_salient_commands']} salient commands reach the target's object")
        stopped = (f"reuse stopped in {stop['stopped']} of {stop['runs']} abandoning runs"
                   + (f" (median step {stop['median_step']:.0f})" if stop["stopped"] else ""))
        med = {c: r[f"median_mm_{c}"] for c in ("no reuse", "reuse", "abandoning reuse")}
        lines.append(f"- **{title}** ({r['kind']}): {reach}; {stopped}. Median early error "
                     f"{med['no reuse']:.1f} mm without reuse, {med['reuse']:.1f} mm with plain reuse, "
                     f"{med['abandoning reuse']:.1f} mm abandoning; unproductive reuse steps per run "
                     f"{r[f'wasted_steps_{REUSE}']:.0f} plain, {r[f'wasted_steps_{ABANDONING}']:.0f} abandoning.")
    lines.append("")
    for v in claims["verdicts"]:
        lines.append(f"- {v['claim'][0].upper() + v['claim'][1:]}: **{'yes' if v['holds'] else 'no'}**.")
    return "\n".join(lines) + "\n"

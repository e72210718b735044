"""The two experiments after the paper's discussion (section VII), as figures and claims tables.

Learners: does reuse cut the early error under each learner (the paper's LWLR + L-BFGS-B, and
nearest-neighbour mutation)? Abandon: on a similar pair (cube -> ball) and a truly dissimilar one,
early error with plain reuse, with abandoning reuse and without reuse, and the step where the
abandoning runs stopped reusing.

Every test is one-sided Mann-Whitney U over repetitions (unpaired: the runs with and without reuse
use different seeds), at the significance `alpha` (0.05).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from ..store.runfiles import read_run
from ..salience import salient
from .data import evaluation_frame, pair_title
from .figures import ERROR_LABEL, T_LABEL, _band, _grid
from .style import Style

NO_REUSE, REUSE, ABANDONING = "no reuse", "reuse", "abandoning reuse"
ABANDON_CONDITIONS = (NO_REUSE, REUSE, ABANDONING)


def _early(curves: pd.DataFrame, window) -> pd.DataFrame:
    """Per run: the mean e(t) over the window, keyed by every label column of `curves`."""
    t0, t1 = window
    sel = curves[(curves["t"] >= t0) & (curves["t"] <= t1)]
    if sel.empty:
        raise ValueError(f"no evaluation tick in the window [{t0}, {t1}]")
    keys = [k for k in curves.columns if k not in ("t", "error_mean", "error_median", "coverage_mm2")]
    return sel.groupby(keys, as_index=False)["error_mean"].mean().rename(columns={"error_mean": "early_error"})


def one_sided_lower(a, b) -> float:
    """p-value of "a is lower than b" (Mann-Whitney U), NaN with fewer than two runs a side."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size < 2 or b.size < 2:
        return float("nan")
    return float(stats.mannwhitneyu(a, b, alternative="less").pvalue)


def _summary(values) -> dict:
    v = np.asarray(values, float)
    return {"runs": int(v.size), "median_mm": float(np.median(v)), "mean_mm": float(np.mean(v)),
            "q1_mm": float(np.quantile(v, 0.25)), "q3_mm": float(np.quantile(v, 0.75))}


def curves(groups) -> pd.DataFrame:
    """One evaluation frame from `groups`: (condition, extra labels, paths, labels), labels being
    [source, target, rep] for a reuse condition and [target, rep] for no reuse."""
    frames = []
    for condition, extra, paths, labels in groups:
        if len(paths) != len(labels):
            raise ValueError(f"{condition}: {len(paths)} evaluation files but {len(labels)} labels")
        if not paths:
            continue
        entries = [{"path": p, "condition": "reuse" if condition != NO_REUSE else NO_REUSE,
                    "source": "" if condition == NO_REUSE else lab[0], "target": lab[-2], "rep": lab[-1]}
                   for p, lab in zip(paths, labels)]
        frame = evaluation_frame(entries)
        frame["condition"] = condition
        for key, value in extra.items():
            frame[key] = value
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)


# -- learners ----------------------------------------------------------------------------------

def learner_claims(curves: pd.DataFrame, pairs, learners, window, alpha: float = 0.05) -> dict:
    """Per learner and pair: early error with and without reuse and the one-sided test.

    `curves` is an evaluation frame (reuse.plots.data) with a `learner` column; `pairs` are
    "source->target" names."""
    e = _early(curves, window)
    rows = []
    for learner in learners:
        for pair in pairs:
            target = pair.split("->")[1]
            mine = e[e["learner"] == learner]
            with_ = mine.loc[(mine["condition"] == REUSE) & (mine["pair"] == pair), "early_error"]
            without = mine.loc[(mine["condition"] == NO_REUSE) & (mine["target"] == target), "early_error"]
            if with_.empty or without.empty:
                raise ValueError(f"learner {learner}, pair {pair}: no evaluation with or without reuse")
            w, wo = _summary(with_), _summary(without)
            p = one_sided_lower(with_, without)
            rows.append({"learner": learner, "pair": pair, "window": list(window), "runs_with": w["runs"],
                         "runs_without": wo["runs"], "median_with_mm": w["median_mm"],
                         "median_without_mm": wo["median_mm"], "mean_with_mm": w["mean_mm"],
                         "mean_without_mm": wo["mean_mm"],
                         "reduction_pct": 100.0 * (wo["mean_mm"] - w["mean_mm"]) / wo["mean_mm"],
                         "p_lower_with_reuse": p, "reuse_cuts_early_error": bool(p < alpha)})
    verdicts = []
    for pair in pairs:
        per = [r for r in rows if r["pair"] == pair]
        holds = [r["learner"] for r in per if r["reuse_cuts_early_error"]]
        verdicts.append({"pair": pair, "holds_under": holds, "under_every_learner": len(holds) == len(per)})
    return {"window": list(window), "alpha": alpha, "test": "one-sided Mann-Whitney U over repetitions",
            "learners": list(learners), "rows": rows, "verdicts": verdicts}


def learner_markdown(claims: dict) -> str:
    t0, t1 = claims["window"]
    lines = [f"Early error: mean e(t) for t in [{t0}, {t1}] per run (mm); median over repetitions. "
             f"Test: {claims['test']}, reuse lower than without, alpha = {claims['alpha']:g}.", "",
             "| learner | pair | runs with / without | median without (mm) | median with (mm) | "
             "mean reduction | p | reuse cuts early error |",
             "|---|---|---|---|---|---|---|---|"]
    for r in claims["rows"]:
        lines.append(f"| {r['learner']} | {pair_title(r['pair'])} | {r['runs_with']} / {r['runs_without']} | "
                     f"{r['median_without_mm']:.1f} | {r['median_with_mm']:.1f} | {r['reduction_pct']:+.0f} % | "
                     f"{r['p_lower_with_reuse']:.3g} | {'yes' if r['reuse_cuts_early_error'] else 'no'} |")
    lines += ["", "| pair | reuse cuts early error under | under every learner |", "|---|---|---|"]
    for v in claims["verdicts"]:
        lines.append(f"| {pair_title(v['pair'])} | {', '.join(v['holds_under']) or 'none'} | "
                     f"{'yes' if v['under_every_learner'] else 'no'} |")
    return "\n".join(lines) + "\n"


def learner_curves(curves: pd.DataFrame, pairs, learners, style: Style = Style()):
    """e(t) with and without reuse, one panel per pair (columns) and learner (rows): median over
    repetitions and the inter-quartile band, as Fig. 5."""
    style.apply()
    colours = style.colours((NO_REUSE, REUSE))
    fig, axes = _grid(len(pairs) * len(learners), ncols=len(pairs))
    for i, learner in enumerate(learners):
        mine = curves[curves["learner"] == learner]
        for j, pair in enumerate(pairs):
            ax = axes[i * len(pairs) + j]
            target = pair.split("->")[1]
            for cond, part in ((NO_REUSE, mine[(mine["condition"] == NO_REUSE) & (mine["target"] == target)]),
                               (REUSE, mine[mine["pair"] == pair])):
                if not part.empty:
                    _band(ax, part, "error_mean", colours[cond], cond)
            _error_axes(ax, f"{pair_title(pair)}, {learner}", ERROR_LABEL if j == 0 else "", fontsize="medium")
    fig.suptitle("Error of the target task with and without reuse, per learner (median, IQR)")
    fig.tight_layout()
    return fig


def _error_axes(ax, title: str, ylabel: str, **title_kw) -> None:
    """Title, labels, limits from zero and legend of an e(t) panel."""
    ax.set_title(title, **title_kw)
    ax.set_xlabel(T_LABEL)
    ax.set_ylabel(ylabel)
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(loc="best", frameon=False, fontsize="small")


# -- abandoning reuse --------------------------------------------------------------------------

def stop_summary(stops, n: int) -> dict:
    """The step where reuse stopped, over the abandoning runs (None: reuse never stopped)."""
    stopped = np.asarray([s for s in stops if s is not None], float)
    out = {"runs": len(stops), "stopped": int(stopped.size), "n": int(n)}
    if stopped.size:
        out.update(median_step=float(np.median(stopped)), min_step=int(stopped.min()), max_step=int(stopped.max()))
    return out


def abandon_claims(curves: pd.DataFrame, similar, dissimilar, window, records: dict, overlap: dict,
                   n: int, alpha: float = 0.05) -> dict:
    """Early error per pair and condition (no reuse, reuse, abandoning reuse), the tests, the stop
    steps and the unproductive (non-salient) reuse steps.

    `curves`: frame of `curves()` whose condition is one of ABANDON_CONDITIONS; `records[pair][cond]`:
    the reuse_record of each REUSE run (cond reuse or abandoning reuse); `overlap[pair]`: the
    reach_overlap of the source's salient commands with the target, summed over repetitions."""
    e = _early(curves, window)
    pairs = list(similar) + list(dissimilar)
    rows = []
    for pair in pairs:
        target = pair.split("->")[1]
        sel = {NO_REUSE: e[(e["condition"] == NO_REUSE) & (e["target"] == target)]["early_error"]}
        for cond in (REUSE, ABANDONING):
            sel[cond] = e[(e["condition"] == cond) & (e["pair"] == pair)]["early_error"]
        for cond, v in sel.items():
            if v.empty:
                raise ValueError(f"pair {pair}: no evaluation for condition '{cond}'")
        row = {"pair": pair, "kind": "similar" if pair in similar else "dissimilar", "window": list(window),
               **{f"{k}_{c}": v for c in ABANDON_CONDITIONS for k, v in _summary(sel[c]).items()
                  if k in ("runs", "median_mm", "mean_mm")},
               "p_reuse_lower_than_no_reuse": one_sided_lower(sel[REUSE], sel[NO_REUSE]),
               "p_abandoning_lower_than_no_reuse": one_sided_lower(sel[ABANDONING], sel[NO_REUSE]),
               "p_abandoning_lower_than_reuse": one_sided_lower(sel[ABANDONING], sel[REUSE]),
               "p_abandoning_higher_than_reuse": one_sided_lower(sel[REUSE], sel[ABANDONING]),
               "stop": stop_summary([r["stopped_at"] for r in records[pair][ABANDONING]], n),
               "source_salient_commands": overlap[pair]["salient"],
               "source_salient_commands_reaching_target": overlap[pair]["reaching"]}
        for cond in (REUSE, ABANDONING):
            recs = records[pair][cond]
            row[f"reuse_steps_{cond}"] = float(np.mean([r["reuse_steps"] for r in recs]))
            row[f"wasted_steps_{cond}"] = float(np.mean([r["reuse_steps"] - r["salient_reuse_steps"] for r in recs]))
        rows.append(row)
    verdicts = []
    for row in rows:
        title = pair_title(row["pair"])
        if row["kind"] == "similar":
            keeps = row["p_abandoning_lower_than_no_reuse"] < alpha and row["stop"]["stopped"] <= row["stop"]["runs"] / 2
            verdicts.append({"claim": f"abandoning reuse keeps the benefit on {title}", "holds": bool(keeps),
                             "evidence": f"median early error {row['median_mm_abandoning reuse']:.1f} mm abandoning vs "
                                         f"{row['median_mm_no reuse']:.1f} mm without reuse "
                                         f"(p = {row['p_abandoning_lower_than_no_reuse']:.3g}); reuse stopped in "
                                         f"{row['stop']['stopped']} / {row['stop']['runs']} runs"})
        else:
            wasted = row[f"wasted_steps_{ABANDONING}"] < row[f"wasted_steps_{REUSE}"]
            verdicts.append({"claim": f"abandoning reuse limits the waste on {title}", "holds": bool(wasted),
                             "evidence": f"unproductive reuse steps per run {row[f'wasted_steps_{ABANDONING}']:.0f} "
                                         f"abandoning vs {row[f'wasted_steps_{REUSE}']:.0f} plain; reuse stopped in "
                                         f"{row['stop']['stopped']} / {row['stop']['runs']} runs"})
            lower = row["p_abandoning_lower_than_reuse"] < alpha
            verdicts.append({"claim": f"abandoning reuse lowers the early error against plain reuse on {title}",
                             "holds": bool(lower),
                             "evidence": f"median early error {row['median_mm_abandoning reuse']:.1f} mm abandoning vs "
                                         f"{row['median_mm_reuse']:.1f} mm plain, {row['median_mm_no reuse']:.1f} mm "
                                         f"without (p = {row['p_abandoning_lower_than_reuse']:.3g})"})
    return {"window": list(window), "alpha": alpha, "test": "one-sided Mann-Whitney U over repetitions",
            "n": int(n), "rows": rows, "verdicts": verdicts}


def _stop_text(stop: dict) -> str:
    if not stop["stopped"]:
        return f"never (0 / {stop['runs']} runs)"
    return (f"{stop['stopped']} / {stop['runs']} runs, median t = {stop['median_step']:.0f} "
            f"(range {stop['min_step']}-{stop['max_step']})")


def _share(k: int, total: int) -> str:
    return f"{k} / {total} ({100.0 * k / total:.1f} %)" if total else "0 / 0"


def abandon_markdown(claims: dict) -> str:
    t0, t1 = claims["window"]
    lines = [f"Early error: mean e(t) for t in [{t0}, {t1}] per run (mm); median over repetitions. "
             f"Test: {claims['test']}, alpha = {claims['alpha']:g}. Unproductive reuse steps: reused commands "
             "with no contact, mean per run.", "",
             "| claim | holds | evidence |", "|---|---|---|"]
    lines += [f"| {v['claim']} | {'yes' if v['holds'] else 'no'} | {v['evidence']} |" for v in claims["verdicts"]]
    lines += ["", "| pair | median without reuse (mm) | median plain reuse (mm) | median abandoning (mm) | "
              "p (plain < without) | p (abandoning < without) | p (abandoning < plain) | "
              "unproductive reuse steps plain / abandoning | reuse stopped | salient source commands reaching the target |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in claims["rows"]:
        lines.append(f"| {pair_title(r['pair'])} ({r['kind']}) | {r['median_mm_no reuse']:.1f} | "
                     f"{r['median_mm_reuse']:.1f} | {r['median_mm_abandoning reuse']:.1f} | "
                     f"{r['p_reuse_lower_than_no_reuse']:.3g} | {r['p_abandoning_lower_than_no_reuse']:.3g} | "
                     f"{r['p_abandoning_lower_than_reuse']:.3g} | {r[f'wasted_steps_{REUSE}']:.0f} / "
                     f"{r[f'wasted_steps_{ABANDONING}']:.0f} | {_stop_text(r['stop'])} | "
                     f"{_share(r['source_salient_commands_reaching_target'], r['source_salient_commands'])} |")
    return "\n".join(lines) + "\n"


def abandon_curves(curves: pd.DataFrame, pairs, records: dict, style: Style = Style()):
    """e(t) without reuse, with plain reuse and with abandoning reuse, one panel per pair (median,
    IQR); a tick on the time axis at each step where an abandoning run stopped reusing."""
    style.apply()
    colours = style.colours(ABANDON_CONDITIONS)
    fig, axes = _grid(len(pairs), ncols=len(pairs), size=(4.2, 3.4))
    for ax, pair in zip(axes, pairs):
        target = pair.split("->")[1]
        parts = {NO_REUSE: curves[(curves["condition"] == NO_REUSE) & (curves["target"] == target)],
                 REUSE: curves[(curves["condition"] == REUSE) & (curves["pair"] == pair)],
                 ABANDONING: curves[(curves["condition"] == ABANDONING) & (curves["pair"] == pair)]}
        for cond, part in parts.items():
            if not part.empty:
                _band(ax, part, "error_mean", colours[cond], cond)
        stops = [r["stopped_at"] for r in records[pair][ABANDONING]]
        steps = [s for s in stops if s is not None]
        if steps:
            ax.plot(steps, np.zeros(len(steps)), "|", color=colours[ABANDONING], ms=12, mew=1.5, clip_on=False,
                    label=f"reuse stopped ({len(steps)} / {len(stops)} runs)")
        _error_axes(ax, pair_title(pair), ERROR_LABEL)
    fig.suptitle("Abandoning unproductive reuse (median, IQR)")
    fig.tight_layout()
    return fig


def reuse_record(path) -> dict:
    """What an abandoning (or plain) REUSE run file says: reuse steps, salient reuse steps, and the
    step where reuse stopped (the metadata's `reuse_abandoned_at`, None if it never stopped)."""
    run = read_run(path)
    reuse = run.columns["strategy"] == "reuse"
    return {"reuse_steps": int(reuse.sum()), "salient_reuse_steps": int(salient(run.columns["effects"][reuse, 2]).sum()),
            "stopped_at": run.meta.get("reuse_abandoned_at")}


def reach_overlap(source_run, target_tasks: dict) -> dict:
    """For each target task (name -> Task): how many of the source run's salient commands bring the
    marker within reach of its object (the scene's exact prefilter), the measure of how
    dissimilar a pair is. Each command's marker path is computed once for every target."""
    from ..sim.environment import marker_path
    from ..sim.scene import scene_for

    c = read_run(source_run).columns
    commands = c["commands"][salient(c["effects"][:, 2])]
    scenes = {name: scene_for(task) for name, task in target_tasks.items()}
    reach = dict.fromkeys(scenes, 0)
    for x in commands:
        time_s, _, marker, _ = marker_path(x)
        for name, scene in scenes.items():
            reach[name] += scene.can_touch(time_s, marker)
    return {name: {"salient": int(len(commands)), "reaching": int(k)} for name, k in reach.items()}


__all__ = ["curves", "learner_claims", "learner_markdown", "learner_curves", "abandon_claims", "abandon_markdown",
           "abandon_curves", "stop_summary", "reuse_record", "reach_overlap", "one_sided_lower"]

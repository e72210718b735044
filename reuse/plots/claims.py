"""The paper's seven claims, each measured from the evaluation and run files (docs/results.md).

Every row holds the paper's words and where they are, the statistic, the paper's threshold, the
measured value with its spread over repetitions (median and inter-quartile range), a p-value where
a test applies, and a status: "holds", "does not hold", "not in this config" (the config has no
pair or task the claim is about) or "not measurable", with the reason (`reason`, also at the end of
the measured text): the statistic cannot be computed or cannot decide (no salient effect, identical
values where a test ranks them, too few repetitions for the test to reach the threshold).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

from ..salience import salient as is_salient
from .data import early_error, energy_distance, pair_title, strategy_counts, window_error

ALPHA = 0.05              # one-sided tests over repetitions
MOTOR_CONTACT_MAX = 0.05  # "about 3 %" (section VI-B2), read as at most 5 %
GOAL_CONTACT_MIN = 0.85   # "more than 85 %" (section VI-B2)
GOAL_STRATEGIES = ("goal-random", "goal-cell")
MIN_DISPLACEMENT_MM = 1.0  # C7: a shorter salient displacement has no meaningful direction

PAPER = {
    "C1": ("Fig. 5 caption; section VI-A1", "Reusing motor command yield dramatic benefit for early learning."),
    "C2": ("Fig. 5 caption; section VI-A1", "Reusing motor command yield dramatic benefit for early learning."),
    "C3": ("Fig. 5 caption", "the advantage of reuse in the cube target task is maintained at the end of the 700 "
           "interactions, whereas in the ball target task this advantage disappears after 400 iterations"),
    "C4": ("Fig. 6 caption; section VI-B1", "Even in situations where is it not useful, the reuse is not detrimental "
           "to the learning performance."),
    "C5": ("section VI-B2", "random motor babbling is expensive in interactions while producing very few salient "
           "observations, here with a collision rate of about 3% over 350+ interactions"),
    "C6": ("section VI-B2", "Goal babbling has a collision rate of more than 85%, over roughly twice as many "
           "interactions."),
    "C7": ("Fig. 7 caption; section VI-B2", "the ball is learned to be moved predominantly on the left in "
           "cube \u2192 ball, compared to the unperturbed task ball"),
}


def spread(values) -> dict:
    """Median and inter-quartile range over repetitions (NaN-free values)."""
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not v.size:
        return {"median": None, "q1": None, "q3": None, "n": 0}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return {"median": float(med), "q1": float(q1), "q3": float(q3), "n": int(v.size)}


def _fmt(s: dict, unit="", scale=1.0, digits=1) -> str:
    if s["median"] is None:
        return "n/a"
    f = f"{{:.{digits}f}}"
    return (f"{f.format(scale * s['median'])}{unit} [{f.format(scale * s['q1'])}\u2013"
            f"{f.format(scale * s['q3'])}] (n = {s['n']})")


def _finite(values) -> np.ndarray:
    v = np.asarray(values, float)
    return v[np.isfinite(v)]


def _mwu(a, b, alternative) -> tuple[float | None, str | None]:
    """One-sided Mann-Whitney U over repetitions, with reuse (a) against without (b): (p, None),
    or (p or None, why the test gives no verdict)."""
    a, b = _finite(a), _finite(b)
    if not a.size or not b.size:
        return None, f"no run {'with' if not a.size else 'without'} reuse"
    if np.ptp(np.r_[a, b]) == 0:
        return None, "every run has the same value, with and without reuse: nothing to rank"
    p = float(stats.mannwhitneyu(a, b, alternative=alternative).pvalue)
    if 1.0 / math.comb(a.size + b.size, a.size) >= ALPHA:  # the smallest p the exact test can give
        return p, (f"too few repetitions ({a.size} with reuse, {b.size} without): the test cannot "
                   f"reach p < {ALPHA}")
    return p, None


def _row(cid, subject, statistic, threshold, measured="", values=None, p=None, holds=None, status=None,
         reason=None) -> dict:
    """A claim's row; a `reason` makes it "not measurable" and ends its measured text."""
    where, words = PAPER[cid]
    if reason is not None:
        status = "not measurable"
        measured = f"{measured}; not measurable: {reason}" if measured else f"not measurable: {reason}"
    if status is None:
        status = "holds" if holds else "does not hold"
    verdict = status in ("holds", "does not hold")
    return {"id": cid, "subject": subject, "where": where, "paper": words, "statistic": statistic,
            "threshold": threshold, "measured": measured, "values": values or {}, "p_value": p,
            "holds": holds if verdict else None, "status": status,
            "reason": None if verdict else (reason or measured)}


def _split(pair: str) -> tuple[str, str]:
    source, target = pair.split("->")
    return source, target


def _pairs_of(setup, source_shape, target_shape, similar=True) -> list[str]:
    shapes = setup["shapes"]
    pool = setup["similar"] if similar else setup["dissimilar"]
    return [p for p in pool if shapes[_split(p)[0]] == source_shape and shapes[_split(p)[1]] == target_shape]


def _with_without(curves, pair, window):
    """Per-run mean e(t) over the window: with reuse (REUSE runs of the pair) and without (EXPLORE
    runs of the target)."""
    e = window_error(curves, pair, window)
    return (e.loc[e["condition"] == "reuse", "early_error"].to_numpy(),
            e.loc[e["condition"] == "no reuse", "early_error"].to_numpy())


def _error_values(with_, without, window) -> dict:
    return {"window": [int(window[0]), int(window[1])], "with_mm": spread(with_), "without_mm": spread(without)}


def _error_text(v) -> str:
    return (f"mean e(t), t in [{v['window'][0]}, {v['window'][1]}]: with reuse {_fmt(v['with_mm'], ' mm')}, "
            f"without {_fmt(v['without_mm'], ' mm')}")


def early_rows(curves, setup) -> list[dict]:
    """C1 (cube -> ball) and C2 (ball -> cube): reuse lowers the early error."""
    rows = []
    window = setup["early_window"]
    stat = (f"per run, mean e(t) over the ticks t in [{window[0]}, {window[1]}]; one-sided Mann-Whitney U over "
            "repetitions, with reuse < without")
    for cid, (a, b) in (("C1", ("cube", "ball")), ("C2", ("ball", "cube"))):
        pairs = _pairs_of(setup, a, b)
        if not pairs:
            rows.append(_row(cid, f"{a} \u2192 {b}", stat, f"p < {ALPHA}", status="not in this config",
                             measured=f"no {a} \u2192 {b} pair at the same place in this config"))
        for pair in pairs:
            with_, without = _with_without(curves, pair, window)
            p, reason = _mwu(with_, without, "less")
            v = _error_values(with_, without, window)
            rows.append(_row(cid, pair_title(pair), stat, f"p < {ALPHA}", _error_text(v), v, p,
                             holds=reason is None and p < ALPHA, reason=reason))
    return rows


def late_rows(curves, setup) -> list[dict]:
    """C3: the advantage lasts to the end for a cube target, and is gone from t = 400 for a ball
    target; each in the late window and in the last interactions of the run."""
    n, late, last = setup["n"], setup["late_window"], setup["end_window"]
    windows = [tuple(late), (n - last, n)]
    rows = []
    specs = (("cube", "maintained: p < {a} in each window", True),
             ("ball", "disappeared: p \u2265 {a} in each window", False))
    for target, threshold, maintained in specs:
        same_place = setup["similar"] + [p for p in setup["pairs"] if len(set(_split(p))) == 1]
        pairs = [p for p in same_place if setup["shapes"][_split(p)[1]] == target]
        stat = ("per run, mean e(t) over each window " + " and ".join(f"[{w[0]}, {w[1]}]" for w in windows)
                + "; one-sided Mann-Whitney U over repetitions, with reuse < without")
        if not pairs:
            rows.append(_row("C3", f"{target} target", stat, threshold.format(a=ALPHA), status="not in this config",
                             measured=f"no pair with a {target} target at the source's place in this config"))
        for pair in pairs:
            values, ps, texts, reasons = {}, [], [], []
            for name, w in zip(("late", "end"), windows):
                try:
                    with_, without = _with_without(curves, pair, w)
                except ValueError:  # no tick in the window (a short run)
                    ps.append(None)
                    reasons.append(f"{name} window: no evaluation tick in [{w[0]}, {w[1]}]")
                    continue
                p, reason = _mwu(with_, without, "less")
                values[name] = {**_error_values(with_, without, w), "p_value": p}
                ps.append(p)
                texts.append(f"{_error_text(values[name])}, p = {_p(p)}")
                if reason is not None:
                    reasons.append(f"{name} window: {reason}")
            if reasons:
                rows.append(_row("C3", pair_title(pair), stat, threshold.format(a=ALPHA), "; ".join(texts), values,
                                 reason="; ".join(reasons)))
                continue
            ok = all(p < ALPHA for p in ps) if maintained else all(p >= ALPHA for p in ps)
            rows.append(_row("C3", pair_title(pair), stat, threshold.format(a=ALPHA), "; ".join(texts), values,
                             max(ps) if maintained else min(ps), holds=ok))
    return rows


def detriment_rows(curves, setup) -> list[dict]:
    """C4: on a dissimilar pair (the target elsewhere) reuse does not raise the error."""
    n = setup["n"]
    stat = (f"per run, mean e(t) over the whole run, t in [1, {n}]; one-sided Mann-Whitney U over repetitions, "
            "with reuse > without")
    threshold = f"not detrimental: p \u2265 {ALPHA}"
    if not setup["dissimilar"]:
        return [_row("C4", "dissimilar pair", stat, threshold, status="not in this config",
                     measured="no pair whose target is at another place than its source in this config")]
    rows = []
    for pair in setup["dissimilar"]:
        with_, without = _with_without(curves, pair, (1, n))
        p, reason = _mwu(with_, without, "greater")
        v = _error_values(with_, without, (1, n))
        rows.append(_row("C4", pair_title(pair), stat, threshold, _error_text(v), v, p,
                         holds=reason is None and p >= ALPHA, reason=reason))
    return rows


def _rates(runs: dict, task: str, strategies) -> tuple[list, list, int, int]:
    """Per repetition salient rate and totals of the given strategies in EXPLORE runs of a task."""
    rates, totals, salient_sum, total_sum = [], [], 0, 0
    for (name, _rep), effects in sorted(runs.items()):
        if name != task:
            continue
        part = effects[effects["strategy"].isin(strategies)]
        salient, total = int(is_salient(part["saliency"]).sum()), int(len(part))
        salient_sum, total_sum = salient_sum + salient, total_sum + total
        totals.append(total)
        rates.append(salient / total if total else float("nan"))
    return rates, totals, salient_sum, total_sum


def contact_rows(runs, setup) -> list[dict]:
    """C5: random motor babbling touches the ball in at most 5 % of its interactions; C6: goal
    babbling in more than 85 %. EXPLORE runs on each ball task, pooled and per repetition."""
    balls = sorted(t for t in setup["explored"] if setup["shapes"][t] == "ball")
    rows = []
    specs = (("C5", ("motor",), "random motor babbling", f"\u2264 {100 * MOTOR_CONTACT_MAX:g} %", False),
             ("C6", GOAL_STRATEGIES, "goal babbling", f"> {100 * GOAL_CONTACT_MIN:g} %", True))
    for cid, strategies, what, threshold, above in specs:
        stat = (f"salient / total interactions of {what} in EXPLORE on the ball, pooled over repetitions and "
                "per repetition (the median must pass too)")
        if not balls:
            rows.append(_row(cid, "ball", stat, threshold, status="not in this config",
                             measured="no ball task is explored in this config"))
        for task in balls:
            rates, totals, salient, total = _rates(runs["explore"], task, strategies)
            per_rep = spread(rates)
            pooled = salient / total if total else None
            values = {"pooled": pooled, "salient": salient, "total": total, "per_repetition": per_rep,
                      "rates": [None if not np.isfinite(r) else float(r) for r in rates],
                      "interactions_per_run": spread(totals)}
            if pooled is None or per_rep["median"] is None:
                rows.append(_row(cid, task, stat, threshold, values=values, reason=f"no {what} interaction"))
                continue
            if not any(is_salient(e["saliency"]).any() for (name, _), e in runs["explore"].items() if name == task):
                rows.append(_row(cid, task, stat, threshold, values=values,
                                 reason=f"no salient effect in any EXPLORE run of {task} (the object is never "
                                        "touched): no contact rate to compare"))
                continue
            limit = GOAL_CONTACT_MIN if above else MOTOR_CONTACT_MAX
            passes = (lambda r: r > limit) if above else (lambda r: r <= limit)
            text = (f"pooled {100 * pooled:.1f} % ({salient} / {total}); per repetition {_fmt(per_rep, ' %', 100)}; "
                    f"{sum(passes(r) for r in rates if np.isfinite(r))} of {len(rates)} repetitions pass; "
                    f"{_fmt(spread(totals), digits=0)} interactions per run")
            rows.append(_row(cid, task, stat, threshold, text, values,
                             holds=bool(passes(pooled) and passes(per_rep["median"]))))
    return rows


def _salient_xy(effects: pd.DataFrame, t_from: int | None = None) -> np.ndarray:
    part = effects if t_from is None else effects[effects["t"] >= t_from]
    part = part[is_salient(part["saliency"])]
    return part[["dx", "dy"]].to_numpy(float)


def directions(xy: np.ndarray) -> np.ndarray:
    """Unit vectors of the displacements at least MIN_DISPLACEMENT_MM long (the side they point to)."""
    norm = np.linalg.norm(xy, axis=1)
    keep = norm >= MIN_DISPLACEMENT_MM
    return xy[keep] / norm[keep, None]


def resultant_length(units: np.ndarray) -> float:
    """Length of the mean unit vector: 0 for directions spread evenly, 1 for all one way."""
    return float(np.linalg.norm(units.mean(axis=0))) if len(units) else float("nan")


def _signed_rank_reason(diffs) -> str | None:
    """Why the paired one-sided signed-rank test over repetitions gives no verdict, or None."""
    used = int(np.count_nonzero(diffs))  # the test drops zero differences
    if not len(diffs):
        return "no repetition with at least two salient effects in each run"
    if not used:
        return "the same distance with and without reuse in every repetition: nothing to rank"
    if 0.5 ** used >= ALPHA:  # the smallest p the exact one-sided test can give
        return f"too few repetitions with a difference ({used}): the test cannot reach p < {ALPHA}"
    return None


def skew_rows(runs, setup) -> list[dict]:
    """C7: at the end of learning the directions of the target's salient effects are closer to the
    source's with reuse than without: energy distance per repetition, paired one-sided Wilcoxon."""
    n, last = setup["n"], setup["effects_window"]
    t_from = max(0, n - last)
    stat = (f"per repetition r, energy distance between the directions (unit vectors) of the salient (dx, dy) "
            f"of the target's last {last} interactions and of all salient (dx, dy) of the source's EXPLORE run r, "
            "with reuse (REUSE run r) and without (EXPLORE run r on the target); paired one-sided Wilcoxon "
            "signed-rank over repetitions, with < without")
    threshold = f"p < {ALPHA}"
    pairs = _pairs_of(setup, "cube", "ball")
    if not pairs:
        return [_row("C7", "cube \u2192 ball", stat, threshold, status="not in this config",
                     measured="no cube \u2192 ball pair at the same place in this config")]
    rows = []
    for pair in pairs:
        source, target = _split(pair)
        dist = {"with": [], "without": [], "with_xy": [], "without_xy": [], "source_bias": []}
        for (name, rep), effects in sorted(runs["reuse"].items()):
            if name != pair or (source, rep) not in runs["explore"] or (target, rep) not in runs["explore"]:
                continue
            ref = _salient_xy(runs["explore"][(source, rep)])
            dist["source_bias"].append(resultant_length(directions(ref)))
            for key, run in (("with", effects), ("without", runs["explore"][(target, rep)])):
                xy = _salient_xy(run, t_from)
                dist[key].append(energy_distance(directions(xy), directions(ref)))
                dist[f"{key}_xy"].append(energy_distance(xy, ref))
        a, b = np.asarray(dist["with"], float), np.asarray(dist["without"], float)
        ok = np.isfinite(a) & np.isfinite(b)
        values = {"t_from": t_from, "with": spread(a[ok]), "without": spread(b[ok]),
                  "differences": [float(x) for x in (a - b)[ok]], "repetitions_used": int(ok.sum()),
                  "repetitions": int(a.size), "with_xy_mm": spread(dist["with_xy"]),
                  "without_xy_mm": spread(dist["without_xy"]), "source_bias": spread(dist["source_bias"])}
        text = (f"energy distance of directions to the source's, t \u2265 {t_from}: with reuse "
                f"{_fmt(values['with'], digits=3)}, without {_fmt(values['without'], digits=3)} "
                f"(of the (dx, dy) themselves: with {_fmt(values['with_xy_mm'], ' mm')}, "
                f"without {_fmt(values['without_xy_mm'], ' mm')}); the source's side bias (mean resultant length "
                f"of its directions, 0 none, 1 all one way) {_fmt(values['source_bias'], digits=2)}")
        reason = _signed_rank_reason((a - b)[ok])
        if reason is not None:
            rows.append(_row("C7", pair_title(pair), stat, threshold, text, values, reason=reason))
            continue
        p = float(stats.wilcoxon(a[ok], b[ok], alternative="less").pvalue)
        rows.append(_row("C7", pair_title(pair), stat, threshold, text, values, p, holds=p < ALPHA))
    return rows


def count_table(runs) -> dict:
    """Salient / total per strategy pooled over repetitions, per run set (Fig. 7's panel labels)."""
    groups = {}
    for kind, label in (("explore", "EXPLORE {}"), ("reuse", "REUSE {}")):
        for (name, _rep), effects in sorted(runs[kind].items()):
            groups.setdefault(label.format(pair_title(name) if "->" in name else name), []).append(effects)
    table = {}
    for name, frames in groups.items():
        rows = strategy_counts(pd.concat(frames, ignore_index=True), "strategy").to_dict("records")
        table[name] = {r["strategy"]: {"salient": int(r["salient"]), "total": int(r["total"]),
                                       "rate": r["salient"] / r["total"] if r["total"] else 0.0} for r in rows}
    return table


def measure_claims(curves: pd.DataFrame, runs: dict, setup: dict) -> dict:
    """All seven claims. `runs`: {"explore": {(task, rep): effects}, "reuse": {(pair, rep): effects}}
    (effects frames of reuse.plots.data.effects_frame; pairs as "cube->ball"). `setup`: n, shapes
    {task: shape}, similar / dissimilar pair lists, early_window, late_window, end_window (last
    interactions for C3), effects_window (last interactions for C7)."""
    setup = {**setup, "explored": sorted({task for task, _ in runs["explore"]})}
    rows = (early_rows(curves, setup) + late_rows(curves, setup) + detriment_rows(curves, setup)
            + contact_rows(runs, setup) + skew_rows(runs, setup))
    early = {p: _error_values(*_with_without(curves, p, setup["early_window"]), setup["early_window"])
             for p in setup["pairs"]}
    return {"alpha": ALPHA, "setup": {k: v for k, v in setup.items() if k != "explored"}, "rows": rows,
            "early": early, "counts": count_table(runs)}


def _p(p) -> str:
    return "\u2013" if p is None else f"{p:.3g}"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def claims_markdown(claims: dict, heading: str = "#") -> str:
    """The claims table, then the early error per pair and the salient / total counts."""
    rows = claims["rows"]
    held = sum(r["status"] == "holds" for r in rows)
    tested = sum(r["status"] in ("holds", "does not hold") for r in rows)
    lines = [f"{heading} The paper's claims as measured", "",
             f"{held} of {tested} measured rows hold (alpha = {claims['alpha']}, one-sided).", "",
             "| claim | on | paper (where) | statistic | threshold | measured: median [IQR] over repetitions | p "
             "| verdict |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| " + " | ".join(_cell(x) for x in (
            r["id"], r["subject"], f"\u201c{r['paper']}\u201d ({r['where']})", r["statistic"], r["threshold"],
            r["measured"], _p(r["p_value"]), f"**{r['status']}**" if r["status"] == "does not hold"
            else r["status"])) + " |")
    lines += ["", f"{heading}# Early error per pair", "",
              "| pair | window | without reuse (mm) | with reuse (mm) |", "|---|---|---|---|"]
    for p, v in claims["early"].items():
        lines.append(f"| {pair_title(p)} | {v['window']} | {_fmt(v['without_mm'])} | {_fmt(v['with_mm'])} |")
    lines += ["", f"{heading}# Salient / total interactions per strategy (pooled over repetitions)", "",
              "| runs | strategy | salient / total | rate |", "|---|---|---|---|"]
    for name, per in claims["counts"].items():
        for s, v in per.items():
            lines.append(f"| {name} | {s} | {v['salient']} / {v['total']} | {100 * v['rate']:.1f} % |")
    return "\n".join(lines) + "\n"

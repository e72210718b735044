"""The paper's claims as numbers: early-error reduction, no harm on the dissimilar pair, and the
salient / total counts per strategy (docs/method.md section 6)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from .data import curves_for_pair, early_error, pair_title, strategy_counts


def _compare(curves: pd.DataFrame, pair: str, window) -> dict:
    e = early_error(curves_for_pair(curves, pair), window)
    without = e.loc[e["condition"] == "no reuse", "early_error"].to_numpy()
    with_ = e.loc[e["condition"] == "reuse", "early_error"].to_numpy()
    out = {"pair": pair, "window": list(window), "runs_without": int(without.size), "runs_with": int(with_.size),
           "mean_without_mm": float(np.mean(without)), "mean_with_mm": float(np.mean(with_)),
           "median_without_mm": float(np.median(without)), "median_with_mm": float(np.median(with_))}
    out["reduction_pct"] = 100.0 * (out["mean_without_mm"] - out["mean_with_mm"]) / out["mean_without_mm"]
    if without.size > 1 and with_.size > 1:
        # one-sided: is the error with reuse lower? and two-sided for "no harm"
        out["p_lower_with_reuse"] = float(stats.mannwhitneyu(with_, without, alternative="less").pvalue)
        out["p_higher_with_reuse"] = float(stats.mannwhitneyu(with_, without, alternative="greater").pvalue)
    return out


def measure_claims(curves: pd.DataFrame, pairs, window, similar, dissimilar, counts: dict,
                   n: int, alpha: float = 0.05) -> dict:
    """Compare early error for every pair; `counts` maps run-set name -> effects frame."""
    early = {p: _compare(curves, p, window) for p in pairs}
    whole = {p: _compare(curves, p, (0, n)) for p in pairs}
    verdicts = []
    for p in similar:
        if p in early:
            c = early[p]
            ok = c["mean_with_mm"] < c["mean_without_mm"]
            verdicts.append({"claim": f"reuse cuts early error on {pair_title(p)}", "holds": bool(ok),
                             "evidence": f"mean e(t), t in {window}: {c['mean_with_mm']:.1f} mm with vs "
                                         f"{c['mean_without_mm']:.1f} mm without ({c['reduction_pct']:+.0f} %), "
                                         f"p = {c.get('p_lower_with_reuse', float('nan')):.3g}"})
    for p in dissimilar:
        if p in whole:
            c = whole[p]
            harmed = c.get("p_higher_with_reuse", 1.0) < alpha
            verdicts.append({"claim": f"reuse is not detrimental on {pair_title(p)}", "holds": not harmed,
                             "evidence": f"mean e(t) over the whole run: {c['mean_with_mm']:.1f} mm with vs "
                                         f"{c['mean_without_mm']:.1f} mm without, p(higher) = "
                                         f"{c.get('p_higher_with_reuse', float('nan')):.3g}"})
    table = {}
    for name, effects in counts.items():
        rows = strategy_counts(effects, "strategy").to_dict("records")
        table[name] = {r["strategy"]: {"salient": int(r["salient"]), "total": int(r["total"]),
                                       "rate": r["salient"] / r["total"] if r["total"] else 0.0} for r in rows}
    motor = [v["motor"] for v in table.values() if "motor" in v]
    goal = [v[s] for v in table.values() for s in ("goal-random", "goal-cell") if s in v]
    if motor and goal:
        m_rate = sum(x["salient"] for x in motor) / max(1, sum(x["total"] for x in motor))
        g_rate = sum(x["salient"] for x in goal) / max(1, sum(x["total"] for x in goal))
        verdicts.append({"claim": "random motor babbling rarely touches the object, goal babbling mostly does",
                         "holds": bool(m_rate < 0.1 and g_rate > 0.5),
                         "evidence": f"contact rate motor {100 * m_rate:.1f} %, goal {100 * g_rate:.1f} %"})
    return {"early": early, "whole_run": whole, "counts": table, "verdicts": verdicts}


def claims_markdown(claims: dict) -> str:
    lines = ["# The paper's claims as measured", "", "| claim | holds | evidence |", "|---|---|---|"]
    lines += [f"| {v['claim']} | {'yes' if v['holds'] else 'no'} | {v['evidence']} |" for v in claims["verdicts"]]
    lines += ["", "## Early error per pair", "",
              "| pair | window | mean without (mm) | mean with (mm) | reduction | p (with < without) |",
              "|---|---|---|---|---|---|"]
    for p, c in claims["early"].items():
        lines.append(f"| {pair_title(p)} | {c['window']} | {c['mean_without_mm']:.1f} | {c['mean_with_mm']:.1f} | "
                     f"{c['reduction_pct']:+.0f} % | {c.get('p_lower_with_reuse', float('nan')):.3g} |")
    lines += ["", "## Salient / total interactions per strategy", "", "| runs | strategy | salient / total | rate |",
              "|---|---|---|---|"]
    for name, per in claims["counts"].items():
        for s, v in per.items():
            lines.append(f"| {name} | {s} | {v['salient']} / {v['total']} | {100 * v['rate']:.1f} % |")
    return "\n".join(lines) + "\n"

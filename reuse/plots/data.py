"""Tidy frames from the Parquet files of the workflow (read through reuse.store.runfiles' validators).

Curves frame (one row per run and tick): t, error_mean, error_median, coverage_mm2 plus the
labels condition ("reuse" | "no reuse"), source, target, pair ("cube->ball"; "" for no reuse),
rep. Effects frame (one row per interaction): t, strategy, group (motor | goal | reuse), dx,
dy, saliency, source_row.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..store.runfiles import read_evaluation, read_run
from ..salience import salient as is_salient
from ..pairs import pair_name, pair_title  # noqa: F401  (the plots' names for pairs)


def evaluation_frame(entries) -> pd.DataFrame:
    """Concatenate evaluation files; `entries` are dicts with path, condition, source, target, rep."""
    frames = []
    for e in entries:
        ev = read_evaluation(e["path"]).columns
        frame = pd.DataFrame({k: ev[k] for k in ("t", "error_mean", "error_median", "coverage_mm2")})
        frame["condition"] = e["condition"]
        frame["source"] = e.get("source") or ""
        frame["target"] = e["target"]
        frame["pair"] = pair_name(e["source"], e["target"]) if e["condition"] == "reuse" else ""
        frame["rep"] = int(e["rep"])
        frames.append(frame)
    if not frames:
        raise ValueError("no evaluation files given")
    return pd.concat(frames, ignore_index=True)


def curves_for_pair(curves: pd.DataFrame, pair: str) -> pd.DataFrame:
    """With-reuse rows of the pair and the no-reuse rows (EXPLORE) of its target."""
    target = pair.split("->")[1]
    mask = (curves["pair"] == pair) | ((curves["condition"] == "no reuse") & (curves["target"] == target))
    return curves[mask]


def group_of(strategy) -> np.ndarray:
    s = np.asarray(strategy, dtype=object)
    return np.where(np.isin(s, ("goal-random", "goal-cell")), "goal", s)


def effects_frame(path) -> pd.DataFrame:
    c = read_run(path).columns
    return pd.DataFrame({
        "t": c["t"], "strategy": c["strategy"], "group": group_of(c["strategy"]),
        "dx": c["effects"][:, 0], "dy": c["effects"][:, 1], "saliency": c["effects"][:, 2],
        "source_row": c["source_row"],
    })


def early_error(curves: pd.DataFrame, window) -> pd.DataFrame:
    """Per run: mean of e(t) (error_mean) over the ticks t0 <= t <= t1."""
    t0, t1 = window
    sel = curves[(curves["t"] >= t0) & (curves["t"] <= t1)]
    if sel.empty:
        raise ValueError(f"no evaluation tick in the window [{t0}, {t1}]")
    keys = ["condition", "source", "target", "pair", "rep"]
    return sel.groupby(keys, as_index=False)["error_mean"].mean().rename(columns={"error_mean": "early_error"})


def window_error(curves: pd.DataFrame, pair: str, window) -> pd.DataFrame:
    """Per run of the pair (with reuse) and of its target's EXPLORE (without): mean e(t) over the
    ticks in the window."""
    return early_error(curves_for_pair(curves, pair), window)


def energy_distance(x, y) -> float:
    """Energy distance (mm) between two samples of 2-D points: sqrt(2 E|X-Y| - E|X-X'| - E|Y-Y'|),
    the V-statistic (as scipy.stats.energy_distance in 1-D). NaN when a sample has < 2 points."""
    x, y = np.asarray(x, float).reshape(-1, 2), np.asarray(y, float).reshape(-1, 2)
    if len(x) < 2 or len(y) < 2:
        return float("nan")
    from scipy.spatial.distance import cdist  # here: only the claims need it (scipy.spatial: ~0.2 CPU-s)

    value = 2 * cdist(x, y).mean() - cdist(x, x).mean() - cdist(y, y).mean()
    return float(np.sqrt(max(value, 0.0)))


def strategy_counts(effects: pd.DataFrame, by="strategy") -> pd.DataFrame:
    """Salient and total interactions per strategy (or group)."""
    g = effects.groupby(by)["saliency"]
    out = pd.DataFrame({"salient": g.apply(lambda s: int(is_salient(s).sum())), "total": g.size()})
    return out.reset_index()


def _mean_in_window(path, window) -> float:
    ev = read_evaluation(path).columns
    t = ev["t"]
    sel = (t >= window[0]) & (t <= window[1])
    if not sel.any():
        raise ValueError(f"{path}: no evaluation tick in the window [{window[0]}, {window[1]}]")
    return float(np.mean(ev["error_mean"][sel]))


def sweep_advantage(reuse_paths, reuse_labels, explore_paths, explore_labels, window) -> pd.DataFrame:
    """Per sweep point and seed: early error without reuse (EXPLORE on the target with the same
    k_boot, grid and repetition) minus early error with reuse, in mm (positive = reuse helps).

    Labels: [source, target, p_transfer, k_boot, grid, rep] and [target, k_boot, grid, rep]."""
    base = {}
    for path, (target, k_boot, grid, rep) in zip(explore_paths, explore_labels):
        base[(target, int(k_boot), int(grid), int(rep))] = _mean_in_window(path, window)
    rows = []
    for path, (source, target, p_transfer, k_boot, grid, rep) in zip(reuse_paths, reuse_labels):
        key = (target, int(k_boot), int(grid), int(rep))
        if key not in base:
            raise ValueError(f"{path}: no EXPLORE baseline for target {target}, k_boot {k_boot}, grid {grid}, rep {rep}")
        with_ = _mean_in_window(path, window)
        rows.append({"pair": pair_name(source, target), "p_transfer": float(p_transfer), "k_boot": int(k_boot),
                     "grid": int(grid), "rep": int(rep), "early_error_without_mm": base[key],
                     "early_error_with_mm": with_, "advantage_mm": base[key] - with_})
    return pd.DataFrame(rows)

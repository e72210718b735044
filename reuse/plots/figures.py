"""The paper's figures (docs/method.md section 6) from tidy frames; each function returns a Figure.

Fig. 4: one reused command replayed in the target scene, seen from above.
Fig. 5: e_B(t) with and without reuse for each pair, median and inter-quartile band.
Fig. 6: the dissimilar pair (cube -> cube2), mean over repetitions with a +-1 s.d. band.
Fig. 7: end positions (dx, dy) of the object, split by strategy, "salient / total" per panel.
Coverage: the salient-area measure beside e(t), as Fig. 5.
Sweep: early-error advantage of reuse versus each swept parameter, spread over seeds.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import matplotlib.pyplot as plt
from matplotlib.patches import Circle, Rectangle

from ..salience import salient as is_salient
from .data import curves_for_pair, pair_title
from .style import CONDITIONS, STRATEGY_GROUPS, Style, condition_colours, strategy_colours

T_LABEL = "interactions t"
ERROR_LABEL = "mean error on test goals (mm)"
COVERAGE_LABEL = "coverage of salient effects (mm\u00b2)"


def _grid(n_panels: int, ncols: int = 3, size=(3.6, 3.0), sharey=True):
    ncols = max(1, min(ncols, n_panels))
    nrows = int(np.ceil(n_panels / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows),
                             squeeze=False, sharey=sharey)
    for ax in axes.flat[n_panels:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n_panels])


def _band(ax, frame: pd.DataFrame, value: str, colour, label, centre="median"):
    g = frame.groupby("t")[value]
    t = np.asarray(sorted(frame["t"].unique()))
    if centre == "median":
        mid, lo, hi = g.median(), g.quantile(0.25), g.quantile(0.75)
    else:
        mid = g.mean()
        sd = g.std(ddof=0)
        lo, hi = mid - sd, mid + sd
    n = frame["rep"].nunique()
    ax.plot(t, mid.loc[t], color=colour, label=f"{label} (n = {n})", lw=1.6)
    ax.fill_between(t, lo.loc[t], hi.loc[t], color=colour, alpha=0.25, lw=0)


def _curve_panels(curves: pd.DataFrame, pairs, value, ylabel, style: Style, title, centre="median"):
    style.apply()
    colours = condition_colours(style)
    fig, axes = _grid(len(pairs))
    for ax, pair in zip(axes, pairs):
        sub = curves_for_pair(curves, pair)
        for cond in CONDITIONS:
            part = sub[sub["condition"] == cond]
            if not part.empty:
                _band(ax, part, value, colours[cond], cond, centre)
        ax.set_title(pair_title(pair))
        ax.set_xlabel(T_LABEL)
        ax.set_ylabel(ylabel)
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend(loc="best", frameon=False)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def error_curves(curves: pd.DataFrame, pairs, style: Style = Style()):
    """Fig. 5 analogue: median e_B(t) over repetitions and the inter-quartile band."""
    return _curve_panels(curves, pairs, "error_mean", ERROR_LABEL, style,
                         "Error of the target task with and without reuse (median, IQR)")


def coverage_curves(curves: pd.DataFrame, pairs, style: Style = Style()):
    return _curve_panels(curves, pairs, "coverage_mm2", COVERAGE_LABEL, style,
                         "Coverage of salient effects with and without reuse (median, IQR)")


def robustness(curves: pd.DataFrame, pair: str, style: Style = Style(), dissimilar: bool = True):
    """Fig. 6 analogue: the dissimilar pair, error averaged over repetitions (+-1 s.d.). A config
    without a dissimilar pair shows another one, and the title says so."""
    title = "Reuse on a dissimilar task" if dissimilar else "Reuse (no dissimilar pair in this config)"
    fig = _curve_panels(curves, [pair], "error_mean", ERROR_LABEL, style, f"{title} (mean, \u00b11 s.d.)",
                        centre="mean")
    fig.set_size_inches(5.0, 3.8)
    return fig


def end_positions(panels, style: Style = Style(), limit_mm: float = 150.0):
    """Fig. 7 analogue. `panels`: list of (row title, effects frame, is_reuse_run)."""
    style.apply()
    colours = strategy_colours(style)
    columns = ("all",) + STRATEGY_GROUPS
    fig, axes = plt.subplots(len(panels), len(columns), figsize=(2.9 * len(columns), 2.9 * len(panels)),
                             squeeze=False, sharex=True, sharey=True)
    for row, (title, effects, is_reuse) in enumerate(panels):
        for col, group in enumerate(columns):
            ax = axes[row, col]
            if group == "reuse" and not is_reuse:  # EXPLORE has no reuse babbling
                ax.axis("off")
                continue
            part = effects if group == "all" else effects[effects["group"] == group]
            salient = part[is_salient(part["saliency"])]
            colour = "0.3" if group == "all" else colours[group]
            ax.scatter(salient["dx"], salient["dy"], s=6, color=colour, alpha=0.6, lw=0)
            ax.plot([0], [0], marker="+", color="k", ms=8)
            ax.text(0.03, 0.97, f"{len(salient)} / {len(part)}", transform=ax.transAxes, va="top",
                    ha="left", fontsize="small", bbox=dict(fc="white", ec="0.7", alpha=0.8))
            ax.set_title(f"{title}: {group}", fontsize="medium")
            ax.set_xlim(-limit_mm, limit_mm)
            ax.set_ylim(-limit_mm, limit_mm)
            ax.set_aspect("equal")
            if row == len(panels) - 1:
                ax.set_xlabel("dx (mm)")
            if col == 0:
                ax.set_ylabel("dy (mm)")
    fig.suptitle("Object end positions of salient effects by strategy (salient / total interactions)")
    fig.tight_layout()
    return fig


def reused_command(traj: pd.DataFrame, meta: dict, title: str, style: Style = Style(),
                   interval_s: float = 0.2):
    """Fig. 4 analogue: marker path (grey), first contact (dot), object centre every interval_s."""
    style.apply()
    task = meta.get("task") or {}
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    ax.plot(traj["marker_x"], traj["marker_y"], color="0.55", lw=1.2, label="marker path")
    t_contact = meta.get("first_contact_time_s")
    if t_contact is not None:
        i = int(np.searchsorted(traj["time_s"].to_numpy(), t_contact))
        i = min(i, len(traj) - 1)
        ax.plot(traj["marker_x"].iloc[i], traj["marker_y"].iloc[i], "o", color="0.15", ms=7,
                label=f"first contact (t = {t_contact:.2f} s)")
    step = max(1, int(round(interval_s / max(np.median(np.diff(traj["time_s"])), 1e-9))))
    sample = traj.iloc[::step]
    ax.plot(sample["object_x"], sample["object_y"], "o", color="tab:red", ms=3.5,
            label=f"object centre every {interval_s:g} s")
    if task:
        x0, y0 = task["position_mm"]
        size = task["size_mm"]
        if task.get("shape") == "ball":
            ax.add_patch(Circle((x0, y0), size / 2, fill=False, ec="tab:red", lw=1, ls="--"))
        else:
            ax.add_patch(Rectangle((x0 - size / 2, y0 - size / 2), size, size, fill=False, ec="tab:red",
                                   lw=1, ls="--"))
        cx, cy = task.get("arena_centre_mm", (x0, y0))
        half = task.get("arena_mm", 300.0) / 2
        ax.add_patch(Rectangle((cx - half, cy - half), 2 * half, 2 * half, fill=False, ec="0.8", lw=1))
        ax.set_xlim(cx - half - 10, cx + half + 10)
        ax.set_ylim(cy - half - 10, cy + half + 10)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, robot base frame)")
    ax.set_ylabel("y (mm, robot base frame)")
    ax.set_title(title, fontsize="medium")
    ax.legend(loc="lower left", fontsize="small", frameon=True)
    fig.tight_layout()
    return fig


def sweep_summary(advantage: pd.DataFrame, params=("p_transfer", "k_boot", "grid"), style: Style = Style(),
                  window=(100, 300)):
    """Early-error advantage (no reuse - reuse, mm) versus each swept parameter, one dot per seed
    and combination of the other parameters, with the median and inter-quartile range per value."""
    import seaborn as sns

    style.apply()
    fig, axes = _grid(len(params), ncols=len(params), size=(3.4, 3.2))
    hue = "pair" if advantage["pair"].nunique() > 1 else None
    for ax, p in zip(axes, params):
        sns.stripplot(data=advantage, x=p, y="advantage_mm", hue=hue, ax=ax, size=3, alpha=0.5,
                      dodge=hue is not None, legend=False)
        sns.pointplot(data=advantage, x=p, y="advantage_mm", hue=hue, ax=ax, estimator="median",
                      errorbar=("pi", 50), color="k", markers="D", linestyles="none", dodge=0.4 if hue else False,
                      legend=hue is not None)
        ax.axhline(0, color="k", lw=0.8)
        ax.set_title(f"versus {p}")
        ax.set_xlabel({"p_transfer": "p_transfer", "k_boot": "K_boot (interactions)",
                       "grid": "grid cells per axis"}.get(p, p))
        ax.set_ylabel(f"early-error advantage (mm), t \u2208 [{window[0]}, {window[1]}]")
    fig.suptitle("Advantage of reuse: mean e(t) without minus with reuse")
    fig.tight_layout()
    return fig

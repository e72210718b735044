"""Figure style and deterministic saving (PNG + SVG with no timestamps)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless, and the same rasteriser everywhere

import matplotlib.pyplot as plt  # noqa: E402
from ..files.atomic import atomic_path  # noqa: E402
from ._seaborn import load as _load_seaborn  # noqa: E402

sns = _load_seaborn()  # without scipy.stats: reuse/plots/_seaborn.py

CONDITIONS = ("no reuse", "reuse")
STRATEGY_GROUPS = ("motor", "goal", "reuse")  # goal = goal-random + goal-cell


@dataclass(frozen=True)
class Style:
    """The `plots` keys of the config that change how a figure looks."""

    style: str = "whitegrid"
    context: str = "paper"
    palette: str = "colorblind"
    font_scale: float = 1.0
    dpi: int = 150

    @classmethod
    def from_dict(cls, d: dict | None) -> "Style":
        d = dict(d or {})
        return cls(**{k: d[k] for k in ("style", "context", "palette", "font_scale", "dpi") if k in d})

    def apply(self) -> None:
        sns.set_theme(style=self.style, context=self.context, palette=self.palette, font_scale=self.font_scale)
        plt.rcParams["svg.hashsalt"] = "reuse"  # stable element ids in the SVG

    def colours(self, names) -> dict:
        colours = sns.color_palette(self.palette, len(names))
        return dict(zip(names, colours))


def condition_colours(style: Style) -> dict:
    return style.colours(CONDITIONS)


def strategy_colours(style: Style) -> dict:
    return style.colours(STRATEGY_GROUPS)


def save_figure(fig, png, svg, dpi: int) -> None:
    """Write the figure as PNG and SVG, each atomically, without creation dates."""
    for path, fmt, meta in ((png, "png", {"Software": None}), (svg, "svg", {"Date": None, "Creator": None})):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path, suffix=f".{fmt}") as tmp:
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=meta, bbox_inches="tight")
    plt.close(fig)

"""A source -> target pair and its names: one definition for folders, figures and tables."""

from __future__ import annotations

from typing import NamedTuple


def pair_name(source: str, target: str) -> str:
    return f"{source}->{target}"


def pair_title(pair: str) -> str:
    source, target = pair.split("->")
    return f"{source} \u2192 {target}"


class Pair(NamedTuple):
    source: str
    target: str

    @classmethod
    def of(cls, mapping) -> "Pair":
        """The pair of a config entry ({source, target, ...})."""
        return cls(mapping["source"], mapping["target"])

    @property
    def label(self) -> str:
        """The folder name: `cube-ball` (task names hold no `-`)."""
        return f"{self.source}-{self.target}"

    @property
    def arrow(self) -> str:
        """The name the figure and claims code use: `cube->ball`."""
        return pair_name(self.source, self.target)

    @property
    def title(self) -> str:
        """The name a reader sees: `cube → ball`."""
        return pair_title(self.arrow)

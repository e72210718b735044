"""Abandoning reuse once reused commands prove unproductive (an extension, off by default).

The paper (section VI-B) suggests mitigating the cost of reuse on a dissimilar task by
"recognizing that reuse does not create interesting observation quickly". The rule: after
the first ``window`` reuse steps (30), if fewer than a fraction ``min_salient_fraction`` (0.1)
of them were salient, p_transfer becomes 0 for the rest of the run.

Why these values. Random motor babbling touches a 25 mm object in about 3 % of interactions
(paper VI-B); bins are drawn uniformly and all non-contact effects share one cell, so reused
commands on a similar task mostly come from contact bins and touch far more often. A threshold
of 10 % sits between the two: with 30 reuse steps, a task where reused commands touch no more
often than random babbling (3 %) is abandoned with probability P(X <= 2 | 30, 0.03) = 0.94,
while one where they touch in 30 % of steps is kept with probability 1 - P(X <= 2 | 30, 0.3)
= 0.998. On the default tasks (ball sources, five repetitions) reused commands touched in 97 to
100 % of the first 30 reuse steps on cube and ball, and in none on cube2. Thirty steps is about
60 interactions into a run at p_transfer = 0.5, early in the 300-step K_boot phase, so little is
spent on a useless source.

The decision is a function of the rows observed so far, so replaying a journal on resume
reaches it at the same step.
"""

from __future__ import annotations

from ..salience import salient


class AbandonRule:
    def __init__(self, window: int, min_salient_fraction: float):
        self.window = int(window)
        self.min_salient_fraction = float(min_salient_fraction)
        self.reuse_steps = 0
        self.salient_steps = 0
        self.stopped_at: int | None = None  # the first t at which p_transfer is 0

    def observe(self, t: int, strategy: str, effect) -> None:
        if strategy != "reuse" or self.stopped_at is not None:
            return
        self.reuse_steps += 1
        self.salient_steps += bool(salient(effect[2]))
        if self.reuse_steps == self.window and self.salient_steps / self.window < self.min_salient_fraction:
            self.stopped_at = t + 1

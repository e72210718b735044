"""Side-by-side timings against a git revision: a module of the reuse package as it was at that
revision, and the alternating timing of today's code beside it.

The source comes from `git show` and is executed into a fresh module at run time: nothing is
copied into the tree, and the rest of the package stays today's.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
import types
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def module_at(rev: str, path: str) -> types.ModuleType:
    """`path` (e.g. "reuse/sim/scene.py") at git revision `rev`, as a module of its package."""
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:{path}"], capture_output=True, text=True,
                         check=True).stdout
    package = ".".join(Path(path).parent.parts)
    tag = "".join(c if c.isalnum() else "_" for c in rev)
    module = types.ModuleType(f"{package}._{Path(path).stem}_at_{tag}")
    module.__package__ = package
    sys.modules[module.__name__] = module  # dataclasses look their module up
    exec(compile(src, f"{rev}:{path}", "exec"), module.__dict__)
    return module


def alternate(here, there, items, repeat: int = 3, clock=time.perf_counter):
    """Best-of-`repeat` times of here(item) and there(item), run one after the other for each
    item so that both see the same machine load, and the last pair of results per item:
    (times here, times there, [(result here, result there), ...])."""
    t_here, t_there, results = [], [], []
    for item in items:
        best_here = best_there = math.inf
        for _ in range(repeat):
            t0 = clock()
            a = here(item)
            t1 = clock()
            b = there(item)
            t2 = clock()
            best_here, best_there = min(best_here, t1 - t0), min(best_there, t2 - t1)
        t_here.append(best_here)
        t_there.append(best_there)
        results.append((a, b))
    return t_here, t_there, results

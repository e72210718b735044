"""seaborn, imported without scipy.stats and scipy.cluster.

seaborn imports both when it loads, for its kernel density estimates (scipy.stats.gaussian_kde)
and its clustered heat maps (scipy.cluster.hierarchy), and falls back to its own code where
scipy is missing; the figures here draw neither, and scipy.stats alone took about 0.65 CPU-s of
every figure process. The two are hidden only while seaborn loads: a later `import scipy.stats`
(the claims' tests) imports it as usual.
"""

import importlib
import sys

_HIDDEN = ("scipy.stats", "scipy.cluster")


def load():
    """The seaborn module."""
    if "seaborn" in sys.modules:
        return sys.modules["seaborn"]
    hidden = [name for name in _HIDDEN if name not in sys.modules]
    for name in hidden:
        sys.modules[name] = None  # an import of it raises ImportError
    try:
        return importlib.import_module("seaborn")
    finally:
        for name in hidden:
            if sys.modules.get(name, 0) is None:
                del sys.modules[name]

"""scipy's compiled modules that a run process needs, loaded from their files.

A run needs three of them: LAPACK's Cholesky routines (scipy.linalg._flapack, for the LWLR),
L-BFGS-B (scipy.optimize._lbfgsb, for the inverse) and lfilter's routine
(scipy.signal._sigtools, for the DMP); where numba runs (reuse/robot/_collision_numba.py), also the
BLAS and LAPACK tables it looks up when it starts (scipy.linalg.cython_blas, cython_lapack).
Importing them the usual way runs their packages' __init__, which load every public function
of each: about 0.4 s of every run process, against a few milliseconds for the files.
Each module goes into sys.modules under its own name, so a later `import scipy.linalg` uses
that very module (tested). Where scipy's layout has no such file, or the file does not load on
its own, the module is imported as usual.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

NUMBA_TABLES = ("scipy.linalg.cython_blas", "scipy.linalg.cython_lapack")


def _file_of(name: str) -> Path | None:
    spec = importlib.util.find_spec("scipy")  # locates scipy, imports none of its subpackages
    if spec is None or not spec.submodule_search_locations:
        return None
    *folders, leaf = name.split(".")[1:]
    folder = Path(spec.submodule_search_locations[0], *folders)
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        if (folder / (leaf + suffix)).is_file():
            return folder / (leaf + suffix)
    return None


def load(name: str):
    """The compiled module `name` (e.g. "scipy.optimize._lbfgsb")."""
    if name in sys.modules:
        return sys.modules[name]
    path = _file_of(name)
    if path is None:  # pragma: no cover - another scipy layout
        return importlib.import_module(name)
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    try:
        module = importlib.util.module_from_spec(importlib.util.spec_from_file_location(name, path, loader=loader))
        loader.exec_module(module)
    except ImportError:  # pragma: no cover - a module that needs its package after all
        return importlib.import_module(name)
    sys.modules[name] = module
    return module


def numba_njit():
    """numba's njit, with the tables numba imports when it starts already loaded."""
    for name in NUMBA_TABLES:
        load(name)
    from numba import njit

    return njit

"""A module of the reuse package as it was at a git revision, for side-by-side timings.

The source comes from `git show` and is executed into a fresh module at run time: nothing is
copied into the tree, and the rest of the package stays today's.
"""

from __future__ import annotations

import subprocess
import sys
import types
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def module_at(rev: str, path: str) -> types.ModuleType:
    """`path` (e.g. "reuse/scene.py") at git revision `rev`, as a module of its package."""
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:{path}"], capture_output=True, text=True,
                         check=True).stdout
    package = ".".join(Path(path).parent.parts)
    tag = "".join(c if c.isalnum() else "_" for c in rev)
    module = types.ModuleType(f"{package}._{Path(path).stem}_at_{tag}")
    module.__package__ = package
    sys.modules[module.__name__] = module  # dataclasses look their module up
    exec(compile(src, f"{rev}:{path}", "exec"), module.__dict__)
    return module

"""The repository stands alone: no reference points outside it (a team spec, a shared folder, an
absolute path of a developer's machine, an issue number), and every citation of a
docs/method.md section names a section that exists."""

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# Built from pieces so that this file does not match itself.
OUTSIDE = [re.compile(p) for p in (r"\bSP" + r"EC\b", r"\.\./sha" + "red", r"/wo" + "rk/", r"(?i)\bis" + r"sue #?\d")]
SECTION = re.compile(r"method\.md\)? sections? ((?:\d+(?:\.\d+)?)(?:(?:, | and )\d+(?:\.\d+)?)*)")


def tracked_text_files():
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    for name in out.decode().split("\0"):
        path = REPO / name
        if name and path.is_file():
            try:
                yield name, path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue  # binary


def test_no_reference_points_outside_the_repository():
    hits = [f"{name}:{i}: {line.strip()}"
            for name, text in tracked_text_files()
            for i, line in enumerate(text.splitlines(), 1)
            if any(p.search(line) for p in OUTSIDE)]
    assert not hits, "\n".join(hits[:20])


def test_cited_method_sections_exist():
    method = (REPO / "docs" / "method.md").read_text(encoding="utf-8")
    sections = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)\.? ", method, flags=re.M))
    missing = sorted({f"{name}: section {n}"
                      for name, text in tracked_text_files()
                      for m in SECTION.finditer(text)
                      for n in re.findall(r"\d+(?:\.\d+)?", m.group(1))
                      if n not in sections})
    assert not missing, "\n".join(missing)

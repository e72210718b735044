"""`python -m reuse` ends without the interpreter's teardown: nothing printed or registered is lost."""

import json
import subprocess
import sys


def test_exit_now_keeps_status_output_and_exit_handlers():
    code = ("import atexit, sys; from reuse._exit import exit_now;"
            "atexit.register(lambda: print('handler ran', file=sys.stderr));"
            "print('x' * 100000, end='');"  # more than a pipe's buffer, still in Python's
            "exit_now(3)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 3
    assert out.stdout == "x" * 100000
    assert out.stderr.strip() == "handler ran"


def test_a_stage_process_writes_its_profile_and_its_status(tmp_path):
    """The profiler's record is an exit handler: it is still written; a refused input keeps status 2."""
    env = {"REUSE_PROFILE_DIR": str(tmp_path / "profile"), "PATH": "", "PYTHONPATH": ":".join(sys.path)}
    out = subprocess.run([sys.executable, "-m", "reuse", "evaluate", "--task", "cube", "--run",
                          str(tmp_path / "missing.parquet"), "--out", str(tmp_path / "ev.parquet")],
                         capture_output=True, text=True, env=env)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "missing.parquet" in out.stderr
    records = [json.loads(p.read_text()) for p in (tmp_path / "profile").iterdir()]
    assert len(records) == 1 and records[0]["argv"][0] == "evaluate"

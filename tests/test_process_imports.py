"""What a stage process imports. A run process loads scipy's compiled modules on their own
(reuse._extensions): episodes and inverse queries work without scipy.linalg's,
scipy.optimize's or scipy.signal's __init__, and without numba (the C collision kernel), and a
later import of those packages uses the very modules already loaded. `python -m reuse` runs its
command in its own process: it hands nothing to another one. Reading a stage file does not import pyarrow.dataset, and an evaluation process loads
neither pyarrow.compute nor YAML."""

import os
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

RUN = """
import sys
import numpy as np
from reuse.robot import dmp
from reuse.sim.environment import SimEnvironment
from reuse.learning.inverse import LBFGSBInverse
from reuse.learning.lwlr import LWLRForwardModel
from reuse.sim.task import load_tasks

env = SimEnvironment(load_tasks()["cube"])
b = dmp.motor_bounds()
X = np.random.default_rng(0).uniform(b[:, 0], b[:, 1], size=(60, 26))
Y = np.array([env.execute(x).effect for x in X])  # DMP filter and self-collision kernels
model = LWLRForwardModel(b).fit(X, Y + np.arange(60)[:, None])  # distinct effects
x = LBFGSBInverse(model).infer(np.array([10.0, -5.0, 1.0]))
assert x.shape == (26,) and np.all(np.isfinite(x))
loaded = sorted(m for m in sys.modules if m.startswith("scipy."))
print(loaded)
assert "scipy.linalg" not in sys.modules and "scipy.optimize" not in sys.modules, loaded
assert "scipy.signal" not in sys.modules and "numba" not in sys.modules, loaded

from reuse import _extensions
from reuse.learning import lbfgsb, lwlr
from scipy.linalg import lapack
from scipy.optimize import _lbfgsb, minimize
assert lapack.dpotrf is lwlr._dpotrf and _lbfgsb.setulb is lbfgsb._SETULB
res = minimize(lambda v: ((v - 0.3) ** 2).sum(), np.zeros(3), method="L-BFGS-B", bounds=[(0, 1)] * 3)
assert np.allclose(res.x, 0.3, atol=1e-6), res.x  # scipy's own path runs on the loaded module
assert all(sys.modules[name] is _extensions.load(name) for name in _extensions.NUMBA_TABLES)
"""


READ = """
import sys
import pyarrow as pa
from reuse.store.parquetio import read_table, write_table

path = sys.argv[1]
write_table(pa.table({"x": [1.0, 2.0]}), {"schema": "test"}, path)
table, raw = read_table(path)
assert table.column("x").to_pylist() == [1.0, 2.0] and raw is not None
assert "pyarrow.dataset" not in sys.modules
"""


EVALUATE = """
import sys
from reuse.cli import main

code = main(["evaluate", "--task", sys.argv[1], "--run", sys.argv[2], "--out", sys.argv[3]])
assert code in (0, None), code
extra = [m for m in ("pyarrow.compute", "yaml", "pyarrow.dataset") if m in sys.modules]
assert not extra, extra
"""


def _python(code, *args):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout[-1000:] + proc.stderr[-2000:]


def test_a_run_needs_neither_scipy_linalg_nor_scipy_optimize():
    _python(RUN)


def test_reading_a_stage_file_needs_no_pyarrow_dataset(tmp_path):
    _python(READ, str(tmp_path / "t.parquet"))


def test_an_evaluation_loads_no_pyarrow_compute_or_yaml(tmp_path):
    from reuse.sim.task import resolve_task

    run, task = tmp_path / "run.parquet", resolve_task("cube").to_json()  # the workflow passes JSON
    _python("import sys; from reuse.cli import main; sys.exit(main(sys.argv[1:]))", "explore", "--task", task,
            "--seed", "0", "--n", "30", "--k-boot", "30", "--out", str(run))
    _python(EVALUATE, task, str(run), str(tmp_path / "evaluation.parquet"))


def test_python_m_reuse_runs_its_command_itself(tmp_path):
    """A socket named by the old fork server's variable gets no connection: the command runs here."""
    path = str(tmp_path / "server.sock")
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(1)
    listener.setblocking(False)
    try:
        env = {**os.environ, "PYTHONPATH": str(ROOT), "REUSE_FORKSERVER": path}
        out = subprocess.run([sys.executable, "-m", "reuse", "--version"], capture_output=True, text=True,
                             env=env, timeout=60)
        assert out.returncode == 0 and out.stdout.strip(), out.stderr[-1000:]
        try:
            conn, _ = listener.accept()
        except BlockingIOError:
            conn = None
        assert conn is None, "python -m reuse connected to the socket"
    finally:
        listener.close()


def test_the_workflow_leaves_snakemakes_scheduler_alone():
    """No module replaces a private method of Snakemake's scheduler or cancels its timers."""
    found = [f"{p.relative_to(ROOT)}: {word}" for folder in ("reuse", "workflow") for p in (ROOT / folder).rglob("*")
             if p.suffix in (".py", ".smk") for word in ("_schedule_reevalutation", "threading.Timer")
             if word in p.read_text()]
    assert not found, found


FIGURE = """
import sys
from reuse.plots import figures, style, workflow  # noqa: F401  (what a figure script loads)
assert "seaborn" in sys.modules
loaded = [m for m in ("scipy.stats", "scipy.cluster", "scipy.spatial") if m in sys.modules]
assert not loaded, loaded
from scipy import stats  # the claims' tests still get the real module
assert stats.mannwhitneyu([1, 2, 3], [4, 5, 6]).pvalue > 0
"""


def test_a_figure_process_loads_seaborn_without_scipy_stats():
    """Nor scipy.spatial, which only the claims' energy distance needs."""
    _python(FIGURE)

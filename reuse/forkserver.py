"""A fork server for the workflow's stage processes, on local runs.

Each stage job is a fresh `python -m reuse ...`, and a run process spent about 0.75 CPU-s
before its first interaction: importing numpy, pyarrow, pybullet, scipy's modules and numba,
and loading the compiled kernels; an evaluation about 0.2. The server (started by the
workflow, `start`) pays that once. A job's `python -m reuse` then hands its command line,
working directory, environment and standard streams to the server (`request`), and a forked
copy of the server runs the command: the same code on the same inputs, in a process of its
own, so the same output bytes (tests/test_forkserver.py and the workflow tests compare).

What keeps it safe:
- the server serves only while every module file of the package it loaded is unchanged
  (size, mtime); otherwise it answers "stale" (the job runs the command itself), takes no
  more commands, and exits once those it runs have ended;
- a job that reaches no server runs the command itself;
- a job that dies (Snakemake cancelling it) takes its forked command with it;
- the server exits when the process that started it is gone, and it never builds a scene or
  touches a generator before it forks: a forked command starts from what a fresh one has.

Snakemake `script:` jobs (the figures) are served too: the adapter's first call,
`serve_script()`, hands the job's generated script file to the server, and the fork runs that
very file as `python FILE` would. The server imports the plotting stack (matplotlib, seaborn,
pandas, scipy.stats: about 2 CPU-s a process) at the first such job.

REUSE_FORKSERVER names the server's socket; set it to "off" before starting Snakemake to run
every job as a process of its own.
"""

from __future__ import annotations

import gc
import os
import signal
import struct
import sys

from ._exit import exit_now

ENV = "REUSE_FORKSERVER"
OFF = "off"
_HEADER = struct.Struct("!Q")  # payload length
_STARTED, _STALE = b"S", b"X"
_STATUS = struct.Struct("!i")
_served_script = False  # set in a fork that runs a script: the script's own call returns


def _recv_exact(conn, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            raise ConnectionError("connection closed")
        data += chunk
    return data


# -- the job's side -----------------------------------------------------------------------
def request(path: str, argv: list[str], script: bool = False) -> int | None:
    """Run `argv` through the server at `path` (a `python -m reuse` command line, or with
    `script` a `python FILE ...` one): its exit status, or None when the server did not take
    the command (not there, or stale), so the caller runs it itself."""
    import json
    import socket  # here: every `python -m reuse` imports this module, served or not

    try:
        conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        conn.connect(path)
    except OSError:
        return None
    with conn:
        job = {"argv": argv, "cwd": os.getcwd(), "env": dict(os.environ), "script": script}
        payload = json.dumps(job).encode()
        try:
            socket.send_fds(conn, [_HEADER.pack(len(payload)) + payload], [0, 1, 2])
            answer = _recv_exact(conn, 1)
        except OSError:
            return None
        if answer != _STARTED:
            return None
        try:
            (status,) = _STATUS.unpack(_recv_exact(conn, _STATUS.size))
        except OSError:  # the server went away mid-command: fail the job, never run it twice
            print("error: the fork server stopped while it ran this command", file=sys.stderr)
            return 1
        return status


def serve_script() -> None:
    """First call of a workflow script (`script:` job): run this process's script file in a
    fork of the server and exit with its status; return, and the script runs here, when there
    is no server, it is stale, or this already is the served fork."""
    path = os.environ.get(ENV)
    if _served_script or not path or path == OFF:
        return
    status = request(path, sys.argv, script=True)
    if status is not None:
        exit_now(status)  # the fork ran the script; this job's exit handlers still run


# -- the server's side --------------------------------------------------------------------
def _package_files() -> dict[str, tuple[int, int]]:
    """(size, mtime_ns) of every loaded module file of this package."""
    root = os.path.dirname(os.path.abspath(__file__))
    out = {}
    for module in list(sys.modules.values()):
        path = getattr(module, "__file__", None)
        if path and os.path.abspath(path).startswith(root + os.sep):
            st = os.stat(path)
            out[path] = (st.st_size, st.st_mtime_ns)
    return out


def stale(snapshot: dict[str, tuple[int, int]]) -> bool:
    """Has any file of `snapshot` changed or gone since?"""
    for path, stamp in snapshot.items():
        try:
            st = os.stat(path)
        except OSError:
            return True
        if (st.st_size, st.st_mtime_ns) != stamp:
            return True
    return False


def preload() -> None:
    """Import what the stage commands import and load the compiled kernels, touching no state a
    command reads (no scene, no generator, no file, no pybullet client)."""
    import pyarrow.parquet  # noqa: F401

    from . import arm, dmp, evaluation, runcheck, runfiles  # noqa: F401
    from .cli import build_parser
    from .exploration import explore, reuse, runner, stages, transfer  # noqa: F401
    from .learning import inverse, lbfgsb, lwlr  # noqa: F401

    build_parser()  # imports every subcommand module
    _, q = dmp.joint_trajectories(dmp.motor_bounds().mean(axis=1))  # numba loads its cached kernels
    arm.tip_path(q, rate_hz=dmp.DEFAULT_DMP.rate_hz)


def preload_scripts() -> None:
    """Import what the workflow's scripts import: Snakemake's (the script preamble unpickles
    the job's `snakemake` object) and the whole plotting stack. Nothing is drawn."""
    import snakemake.iocontainers  # noqa: F401
    import snakemake.logging  # noqa: F401

    from .plots import claims, data, experiments, experiments_results, figures, results, style, workflow  # noqa: F401


def _run_script(argv: list[str]) -> int:
    """`python FILE ARGS` in this process: FILE runs as __main__, its folder first on sys.path."""
    import runpy
    import traceback

    global _served_script
    _served_script = True
    sys.path[0] = os.path.dirname(os.path.abspath(argv[0]))
    try:
        runpy.run_path(argv[0], run_name="__main__")
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:
        traceback.print_exc()  # to the script's sys.stderr, as the interpreter would
        return 1
    return 0


def _child(inherited: list, fds: list[int], job: dict) -> None:
    """In the forked process: become the job's command and exit with its status."""
    status = 1
    try:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        for obj in inherited:  # the server's sockets: not the command's
            obj.close()
        for target, fd in enumerate(fds):
            os.dup2(fd, target)
            os.close(fd)
        os.chdir(job["cwd"])
        os.environ.clear()
        os.environ.update(job["env"])
        sys.argv = list(job["argv"])
        from .cli import main

        if job.get("script"):
            status = _run_script(sys.argv)
        else:
            try:
                status = main(sys.argv[1:])
            except SystemExit as exc:  # argparse's usage errors and --help
                status = exc.code if isinstance(exc.code, int) else 1
        exit_now(status)
    except BaseException:  # pragma: no cover - a command's own errors end in main
        import traceback

        traceback.print_exc()
    finally:
        os._exit(status if isinstance(status, int) else 1)


def _accept(listener):
    """One job's request: (connection, its standard streams, the job), read whole."""
    import json
    import socket

    conn, _ = listener.accept()
    msg, fds, _, _ = socket.recv_fds(conn, 1 << 16, 3)
    (size,) = _HEADER.unpack(msg[:_HEADER.size])
    body = msg[_HEADER.size:]
    if len(body) < size:
        body += _recv_exact(conn, size - len(body))
    return conn, fds, json.loads(body)


def serve(path: str, parent: int) -> None:
    """Serve commands on the socket `path` while the process `parent` lives."""
    import selectors
    import socket

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the forked commands themselves
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))  # `stop`: a normal exit, exit handlers included
    preload()
    gc.freeze()  # the forks' collections skip what was preloaded: no scan, no copy of its pages
    snapshot = _package_files()
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path + ".tmp")
    os.replace(path + ".tmp", path)  # the socket appears once the server is ready
    listener.listen(16)
    selector = selectors.DefaultSelector()
    selector.register(listener, selectors.EVENT_READ)
    running: dict = {}  # forked command (pid) -> its job's connection
    accepting, scripts_loaded = True, False
    while (accepting or running) and os.getppid() == parent:
        for key, _ in selector.select(timeout=0.1):
            if key.fileobj is listener:
                conn, fds, job = _accept(listener)
                if stale(snapshot):  # the package changed under the server: no more forks
                    conn.sendall(_STALE)
                    for fd in fds:
                        os.close(fd)
                    conn.close()
                    selector.unregister(listener)
                    listener.close()
                    os.unlink(path)
                    accepting = False  # the commands running go on to their end
                    continue
                if job.get("script") and not scripts_loaded:
                    preload_scripts()
                    gc.freeze()
                    snapshot, scripts_loaded = _package_files(), True
                sys.stdout.flush()
                sys.stderr.flush()
                pid = os.fork()
                if pid == 0:
                    _child([listener, conn, *running.values()], fds, job)
                for fd in fds:
                    os.close(fd)
                conn.sendall(_STARTED)
                running[pid] = conn
                selector.register(conn, selectors.EVENT_READ, pid)
            else:  # the job's end closed before its command ended: the job is gone, so is the command
                selector.unregister(key.fileobj)
                try:
                    os.kill(key.data, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        while running:
            pid, status = os.waitpid(-1, os.WNOHANG)
            if pid == 0:
                break
            conn = running.pop(pid)
            code = os.waitstatus_to_exitcode(status)
            try:
                conn.sendall(_STATUS.pack(code if code >= 0 else 128 - code))
            except OSError:
                pass
            if conn.fileno() in selector.get_map():
                selector.unregister(conn)
            conn.close()


# -- the workflow's side ------------------------------------------------------------------
def start(folder: str):
    """Start a server for this process's jobs; returns (socket path, process) or None when
    REUSE_FORKSERVER is "off". Jobs started before it is ready run on their own."""
    import subprocess

    if os.environ.get(ENV) == OFF:
        return None
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, "reuse-forkserver.sock")
    proc = subprocess.Popen([sys.executable, "-m", "reuse.forkserver", path, str(os.getpid())],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.environ[ENV] = path
    return path, proc


def stop(server) -> None:
    if server is None:
        return
    path, proc = server
    os.environ.pop(ENV, None)
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except Exception:  # pragma: no cover
        proc.kill()
    for leftover in (path, path + ".tmp"):
        try:
            os.unlink(leftover)
        except OSError:
            pass
    try:
        os.rmdir(os.path.dirname(path))  # the folder `start` was given, when nothing else is in it
    except OSError:
        pass


class ForkServer:
    """The fork server of one workflow run, for the Snakefile's onstart, onsuccess and onerror."""

    def __init__(self):
        self._server = None

    def start(self, local: bool) -> None:
        """Start it for a local run (cluster jobs run as processes of their own)."""
        import tempfile

        if local and self._server is None:
            self._server = start(tempfile.mkdtemp(prefix="reuse-"))

    def stop(self) -> None:
        stop(self._server)
        self._server = None


if __name__ == "__main__":
    from reuse.forkserver import serve as _serve  # the module a served script's call sees

    _serve(sys.argv[1], int(sys.argv[2]))

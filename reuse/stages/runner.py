"""Run EXPLORE / REUSE to a run file, journalling every interaction so a killed run resumes.

The journal header pins what the run is (kind, task, parameters, seed, backend, inputs); each
line after it is one Step plus the generator state after that step. Resuming replays the
journalled steps into a fresh Explorer (the forward model, the salient cells and the bins are
functions of the rows), restores the generator state and carries on, so the finished file has
the same rows and parameters as an uninterrupted run with the same seed.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import numpy as np

from ..errors import RunFileError
from ..store.journal import Journal, check_header, journal_path, read_journal
from ..store.runfiles import make_metadata, sha256_file, write_run
from ..exploration.explore import ExplorationParams, Explorer
from ..exploration.step import Step

log = logging.getLogger(__name__)


def _plain(x):
    """JSON round trip, so tuples and numpy scalars compare like what a journal holds."""
    return json.loads(json.dumps(x))


def _replay(jpath, records: list[dict], explorer: Explorer, n: int) -> None:
    """Feed the journalled steps to `explorer`, refusing in one line any that is not the next
    step of this run (line 1 is the header, so step t is on line t + 2)."""
    if len(records) > n:
        raise RunFileError(f"{jpath}: journal holds {len(records)} steps, more than the run's n = {n} "
                           f"(not the journal of this run: delete it to start afresh)")
    for line, rec in enumerate(records, 2):
        t = rec["step"].get("t") if isinstance(rec["step"], dict) else None
        if isinstance(t, bool) or t != explorer.t:
            raise RunFileError(f"{jpath}: line {line} holds step t={json.dumps(t)[:40]}, expected t={explorer.t} "
                               f"(lines out of order or repeated: delete the journal to start afresh)")
        try:
            explorer.observe(Step.from_json(rec["step"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise RunFileError(f"{jpath}: line {line} is not a step of this run "
                               f"({type(exc).__name__}: {str(exc)[:120]})") from None


def run_to_file(kind: str, env, params: ExplorationParams, seed: int, out, *, bins=None, inputs=(),
                resume: bool = False, progress: bool | None = None, fsync: bool | None = None,
                extra_meta: dict | None = None) -> Path:
    """Run ``kind`` ("explore" or "reuse") on ``env`` and write the run file ``out``.

    Journal lines are always flushed, so a killed process loses nothing; fsync (default: on
    hardware only) also survives a power cut, which a simulated run can simply redo."""
    if fsync is None:
        fsync = env.backend == "hardware"
    if kind not in ("explore", "reuse"):
        raise ValueError(kind)
    if (kind == "reuse") != (bins is not None):
        raise ValueError("bins are needed for reuse and only for reuse")
    out = Path(out)
    task = env.task.to_dict()
    header = _plain({"kind": kind, "task": task, "params": params.to_dict(kind), "seed": int(seed),
                     "backend": env.backend, "inputs": {str(p): sha256_file(p) for p in inputs}})
    rng = np.random.default_rng(int(seed))
    explorer = Explorer(env, params, rng, bins=bins)
    jpath = journal_path(out)
    if resume and jpath.exists():
        stored, records, valid = read_journal(jpath)
        check_header(jpath, stored, header)
        _replay(jpath, records, explorer, params.n)
        if records:
            try:
                rng.bit_generator.state = records[-1]["rng"]
            except (KeyError, TypeError, ValueError):
                raise RunFileError(f"{jpath}: line {len(records) + 1} field 'rng' is not a state of the "
                                   f"{type(rng.bit_generator).__name__} generator") from None
        log.info("resuming %s from %s at t=%d", out, jpath, explorer.t)
        journal = Journal.append_to(jpath, valid, fsync=fsync)
    else:
        if jpath.exists():
            log.info("starting afresh: overwriting the journal %s (no --resume)", jpath)
        journal = Journal.create(jpath, header, fsync=fsync)

    bar = None
    if progress is None:
        progress = sys.stderr.isatty()
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=params.n, initial=explorer.t, desc=f"{kind} {env.task.name}", unit="step",
                   file=sys.stderr)

    def on_step(step, ex):
        journal.write({"step": step.to_json(), "rng": ex.rng.bit_generator.state})
        if bar is not None:
            bar.update(1)

    try:
        steps = explorer.run(on_step)
    finally:
        journal.close()
        if bar is not None:
            bar.close()
    if kind == "reuse":  # the first step without reuse babbling, null if reuse never stopped
        extra_meta = {"reuse_abandoned_at": explorer.reuse_abandoned_at, **(extra_meta or {})}
    meta = make_metadata("run", kind, task=task, params=header["params"], seed=int(seed),
                         backend=env.backend, inputs=inputs,
                         environment=_plain(env.describe()) if hasattr(env, "describe") else None,
                         **(extra_meta or {}))
    marker = bool(getattr(env, "records_marker_paths", False))
    write_run(steps, out, meta, motor_dim=explorer.motor_bounds.shape[0], marker_paths=marker)
    journal.remove()
    return out

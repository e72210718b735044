"""What the workflow's plot adapters share: label the inputs, pick Fig. 4's command, save a
figure with its provenance sidecar. Everything takes plain lists and dicts (no snakemake object),
so it is tested without Snakemake."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..store import provenance
from ..files.atomic import atomic_path
from ..errors import RunFileError
from ..store.runfiles import read_run, sha256_file
from ..salience import salient as is_salient
from .data import evaluation_frame
from .style import Style, save_figure


def curve_entries(reuse_paths, reuse_labels, explore_paths, explore_labels) -> list[dict]:
    """Evaluation files with their labels; labels are [source, target, rep] and [target, rep]."""
    if len(reuse_paths) != len(reuse_labels) or len(explore_paths) != len(explore_labels):
        raise ValueError("evaluation inputs and labels differ in length")
    entries = [{"path": p, "condition": "reuse", "source": s, "target": t, "rep": r}
               for p, (s, t, r) in zip(reuse_paths, reuse_labels)]
    entries += [{"path": p, "condition": "no reuse", "source": "", "target": t, "rep": r}
                for p, (t, r) in zip(explore_paths, explore_labels)]
    return entries


def curves_from_inputs(reuse_paths, reuse_labels, explore_paths, explore_labels):
    return evaluation_frame(curve_entries(list(reuse_paths), reuse_labels, list(explore_paths), explore_labels))


def select_reused_command(run_path) -> dict:
    """Fig. 4's command: the first reuse step with a salient effect in the target (else the first
    reuse step; else the first step), with where it came from."""
    run = read_run(run_path)
    c = run.columns
    reuse = np.flatnonzero(c["strategy"] == "reuse")
    salient = reuse[is_salient(c["effects"][reuse, 2])]
    if salient.size:
        row, why = int(salient[0]), "first reuse step with a salient effect"
    elif reuse.size:
        row, why = int(reuse[0]), "no reuse step was salient: first reuse step"
    elif run.n:
        row, why = 0, "the run has no reuse step: its first step"
    else:
        raise RunFileError(f"{run_path}: the run has no rows, expected at least one interaction")
    return {
        "command": [float(v) for v in c["commands"][row]],
        "t": row,
        "strategy": str(c["strategy"][row]),
        "source_row": None if c["source_row"][row] < 0 else int(c["source_row"][row]),
        "recorded_effect": [float(v) for v in c["effects"][row]],
        "why": why,
        "inputs": {str(run_path): sha256_file(run_path)},
    }


def write_json(data, path) -> None:
    with atomic_path(path, suffix=".json") as tmp:
        Path(tmp).write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


def write_text(text: str, path) -> None:
    with atomic_path(path, suffix=".txt") as tmp:
        Path(tmp).write_text(text)


def sidecar_params(params: dict) -> dict:
    """Plain params for the sidecar (drops the label lists, which the inputs already show)."""
    skip = {"reuse_labels", "explore_labels", "explore_count_labels", "reuse_count_labels", "input_seeds"}
    out = {k: v for k, v in params.items() if k not in skip}
    if isinstance(out.get("stage_hashes"), str):
        out["stage_hashes"] = json.loads(out["stage_hashes"])
    return out


def check_input_seeds(inputs, params: dict) -> None:
    """Refuse, in one line, inputs whose lineage holds a run of another seed than the one the config
    gives it (`input_seeds`: {path: seed}, from the rule's params): a file put in another's place."""
    if params.get("input_seeds"):
        provenance.check_seeds([str(i) for i in inputs], dict(params["input_seeds"]))


def save_with_provenance(fig, png, svg, sidecar, inputs, params: dict) -> None:
    """Save PNG + SVG, then the sidecar that hashes them and every input's lineage."""
    check_input_seeds(inputs, params)
    style = Style.from_dict(params)
    save_figure(fig, png, svg, style.dpi)
    write_provenance([png, svg], sidecar, inputs, params, checked=True)


def write_provenance(outputs, sidecar, inputs, params: dict, *, checked: bool = False) -> None:
    if not checked:
        check_input_seeds(inputs, params)
    p = sidecar_params(params)
    record = provenance.build_record(
        [str(o) for o in outputs], [str(i) for i in inputs], str(sidecar),
        params=p, config_hash=p.get("config_hash"), pipeline_hash=p.get("pipeline_hash"),
        stage_hashes=p.get("stage_hashes"))
    provenance.write_record(record, sidecar)

"""Building a run's Workflow Run RO-Crate: the entities with ro-crate-py, the zip by hand (fixed
member order, times and modes), so that one run always gives the same bytes.

Every path is the one the workflow recorded (relative to its working directory), so the crate's
members sit where the sidecars and Parquet metadata say they are. A Parquet file is described
by its sha256 and size; with `with_data` it is a member too. The stages' actions come from the
files' own metadata (Parquet key `reuse`, the figures' sidecars), never from the config.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import zipfile
from datetime import datetime, timezone
from pathlib import Path, PurePosixPath

from ..files.atomic import atomic_path
from ..errors import ReuseError
from ..store.provenance import SUFFIX, file_metadata, load_record, verify
from ..store.runfiles import _git, sha256_file

CRATE_SUFFIX = ".crate.zip"
METADATA = "ro-crate-metadata.json"
PROFILES = {"https://w3id.org/ro/wfrun/process/0.5": ("Process Run Crate", "0.5"),
            "https://w3id.org/ro/wfrun/workflow/0.5": ("Workflow Run Crate", "0.5"),
            "https://w3id.org/ro/wfrun/provenance/0.5": ("Provenance Run Crate", "0.5")}
SHA256 = {"sha256": "https://w3id.org/ro/terms/workflow-run#sha256"}  # the Workflow Run Crate term
LICENSE = "https://spdx.org/licenses/BSD-3-Clause"
WORKFLOW_PARTS = ("workflow/rules/*.smk", "workflow/schemas/*.yaml", "workflow/scripts/*.py",
                  "workflow/report/*", "workflow/envs/*.yaml")
ENVIRONMENT = "environment.txt"
SOFTWARE = ("python", "snakemake", "reuse")  # the versions the run's sidecars record, named first
ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # the earliest a zip can hold: no clock reaches the bytes
FORMATS = {".parquet": "application/vnd.apache.parquet", ".png": "image/png", ".svg": "image/svg+xml",
           ".json": "application/json", ".md": "text/markdown", ".yaml": "application/yaml",
           ".txt": "text/plain", ".smk": "text/x-snakemake", ".py": "text/x-python", ".rst": "text/x-rst"}
_COMMIT = re.compile(r"\+g([0-9a-f]{7,40})")


def crate_path(output_dir: str) -> str:
    """<output_dir>/publish/<the output folder's name>.crate.zip"""
    root = PurePosixPath(os.path.normpath(output_dir))
    return str(root / "publish" / f"{root.name or 'run'}{CRATE_SUFFIX}")


def rule_of(path: str, meta: dict) -> str | None:
    """The workflow rule that writes a file, read from the file's own metadata."""
    schema, kind = meta.get("schema"), meta.get("kind")
    if schema == "provenance":
        return (meta.get("params") or {}).get("fig")
    if schema == "run":
        return {"explore": "explore", "reuse": "reuse_babbling"}.get(kind)
    if schema == "evaluation":
        return {"explore": "evaluate_explore", "reuse": "evaluate_reuse"}.get(meta.get("run_kind"))
    if path.endswith(".json") and "command" in meta and "inputs" in meta:
        return "fig4_command"
    return {"bins": "transfer_bins", "trajectory": "fig4_episode"}.get(schema)


def _inside(path: str) -> bool:
    p = PurePosixPath(path)
    return not p.is_absolute() and ".." not in p.parts and p.as_posix() != METADATA


def _value(v):
    return v if isinstance(v, (str, int, float)) and not isinstance(v, bool) else json.dumps(v, sort_keys=True)


class _Graph:
    """The crate's entities, each file hashed once."""

    def __init__(self, root: Path, with_data: bool):
        from rocrate.rocrate import ROCrate

        self.crate = ROCrate(version="1.1")
        self.crate.metadata.extra_terms.update(SHA256)
        self.root, self.with_data = root, with_data
        self.members: dict[str, Path | None] = {}  # crate path -> file on disk (None: a folder)
        self.ids: dict[str, str] = {}  # recorded path -> @id
        self.meta: dict[str, dict | None] = {}
        self.controls: list[dict] = []  # Provenance Run Crate: each stage's run as a step's execution

    def file(self, path: str, source: Path | None = None, *, member: bool | None = None,
             extra: dict | None = None) -> dict:
        """The data entity of a recorded path ({'@id': ...}); a member when inside the crate's
        root and not a Parquet file left out."""
        if path in self.ids:
            return {"@id": self.ids[path]}
        full = source or (Path(path) if Path(path).is_absolute() else self.root / path)
        if not full.is_file():
            raise ReuseError(f"{path}: file not found (looked in {self.root})")
        if member is None:
            member = _inside(path) and (self.with_data or not path.endswith(".parquet"))
        props = {"name": PurePosixPath(path).name, "sha256": sha256_file(full),
                 "contentSize": str(full.stat().st_size), **(extra or {})}
        fmt = FORMATS.get(full.suffix)
        if fmt:
            props["encodingFormat"] = fmt
        if member:
            ident = PurePosixPath(path).as_posix()
            self.members[ident] = full
        else:  # described, not included: a local identifier, the recorded path beside it
            ident = f"#file/{path}"
            props.update({"@type": "File", "alternateName": path,
                          "description": "not in the crate: identified by its sha256 and size"})
        if member:
            self.crate.add_file(None, ident, properties=props)
        else:
            self.crate.add_jsonld({"@id": ident, **props})
        self.ids[path] = ident
        return {"@id": ident}

    def metadata(self, path: str) -> dict | None:
        if path not in self.meta:
            full = Path(path) if Path(path).is_absolute() else self.root / path
            self.meta[path] = file_metadata(full) if full.suffix in (".parquet", ".json") else None
        return self.meta[path]

    def params(self, action: str, values: dict) -> list[dict]:
        out = []
        for name, v in sorted(values.items()):
            ident = f"{action}/param/{name}"
            self.crate.add_jsonld({"@id": ident, "@type": "PropertyValue", "name": name, "value": _value(v)})
            out.append({"@id": ident})
        return out

    def action(self, rule: str, results: list[str], inputs: list[str], params: dict) -> None:
        ident = f"#action/{results[0]}"
        tool, step = f"#rule/{rule}", f"#step/{rule}"
        if self.crate.get(tool) is None:
            self.crate.add_jsonld({"@id": tool, "@type": "SoftwareApplication", "name": f"rule {rule}",
                                   "description": f"the workflow's rule {rule}", "isPartOf": {"@id": "Snakefile"}})
            self.crate.add_jsonld({"@id": step, "@type": "HowToStep", "name": f"rule {rule}",
                                   "workExample": {"@id": tool}})
        control = f"#control/{results[0]}"
        self.crate.add_jsonld({"@id": control, "@type": "ControlAction", "name": f"run of rule {rule}",
                               "instrument": {"@id": step}, "object": {"@id": ident}})
        self.controls.append({"@id": control})
        self.crate.add_action(self.crate.get(tool), identifier=ident, properties={
            "@type": "CreateAction", "name": f"rule {rule}: {results[0]}",
            "object": [self.file(p) for p in inputs] + self.params(ident, params),
            "result": [self.file(p) for p in results]})
        self.crate.root_dataset.append_to("mentions", self.crate.get(ident))


def run_date(code_versions, repo: Path) -> str:
    """The date the run's code determines: the latest commit date of the code versions its
    files record; SOURCE_DATE_EPOCH where no recorded commit is in the source tree."""
    dates = []
    for version in sorted(code_versions):
        m = _COMMIT.search(version)
        date = _git(repo, "show", "-s", "--format=%cI", m.group(1)) if m else None
        if date:
            dates.append(datetime.fromisoformat(date).astimezone(timezone.utc))
    if dates:
        return max(dates).isoformat()
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "")
    if epoch.isdigit():
        return datetime.fromtimestamp(int(epoch), timezone.utc).isoformat()
    raise ReuseError(f"code_version {sorted(code_versions)}: no recorded commit is in {repo}, so no date "
                     f"for the crate's datePublished; set SOURCE_DATE_EPOCH (seconds) to give one")


def _consistent(sidecars, root: Path) -> None:
    """Publish only a run whose every figure still matches its lineage."""
    for side in sidecars:
        record, _ = load_record(root / side)
        problems, _ = verify(record, root)
        if problems:
            raise ReuseError(f"{side}: the run changed since it was drawn: {problems[0].line()}")


def build_crate(out, *, outputs, lineage, config_files, overrides=None, with_data=False, root=".",
                repo=".", output_dir="data") -> None:
    """Write the crate of a run. `outputs`: the figures, sidecars, claims and results fragment;
    `lineage`: the run files they trace back to (both as the workflow records them, relative to
    `root`); `config_files`: the config files as the run read them; `overrides`: --config."""
    root, repo = Path(root).resolve(), Path(repo).resolve()
    outputs, lineage = sorted(map(str, outputs)), sorted(map(str, lineage))
    sidecars = [p for p in outputs if p.endswith(SUFFIX)]
    _consistent(sidecars, root)
    g = _Graph(root, with_data)
    crate = g.crate

    workflow = crate.add_workflow(repo / "Snakefile", "Snakefile", main=True, lang="snakemake",
                                  properties={"@type": ["File", "SoftwareSourceCode", "ComputationalWorkflow", "HowTo"],
                                              "name": "reuse workflow", "sha256": sha256_file(repo / "Snakefile"),
                                              "contentSize": str((repo / "Snakefile").stat().st_size)})
    g.ids["Snakefile"] = "Snakefile"
    g.members["Snakefile"] = repo / "Snakefile"
    parts = sorted(str(p.relative_to(repo)) for pattern in WORKFLOW_PARTS for p in repo.glob(pattern) if p.is_file())
    sources = [g.file(p, repo / p, member=True, extra={"@type": ["File", "SoftwareSourceCode"]}) for p in parts]
    crate.add_dataset(None, "workflow/", properties={
        "name": "the workflow's rules, config schema, scripts and report captions, which the Snakefile includes",
        "hasPart": sources, "isPartOf": {"@id": "Snakefile"}})
    g.members["workflow/"] = None  # a folder entry: a Dataset is a folder of the payload
    environment = g.file(ENVIRONMENT, repo / ENVIRONMENT, member=True,
                         extra={"description": "every package pinned, as the run's environment was installed"})

    # every file the outputs trace back to, and the versions their sidecars record
    todo, seen, packages, versions = list(outputs) + list(lineage), set(), {}, set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        meta = g.metadata(path) or {}
        if meta.get("code_version"):
            versions.add(meta["code_version"])
        for node in meta.get("inputs") or ():
            todo.append(node if isinstance(node, str) else node["path"])
        if meta.get("schema") == "provenance":
            packages = packages or meta.get("packages") or {}
    names = [n for n in SOFTWARE if n in packages] + sorted(n for n in packages if n not in SOFTWARE)
    software = []
    for name in names:
        ident = f"#software/{name}"
        crate.add_jsonld({"@id": ident, "@type": "SoftwareApplication", "name": name,
                          "version": str(packages[name])})
        software.append({"@id": ident})
    workflow["softwareRequirements"] = software + [environment]
    if packages.get("snakemake"):
        workflow.lang["version"] = str(packages["snakemake"])

    for path in sorted(seen):
        meta = g.metadata(path) or {}
        rule = rule_of(path, meta)
        if rule is None or not path.startswith(output_dir.rstrip("/") + "/"):
            g.file(path)  # a recorded run, or a file no rule of its own writes
            continue
        if meta.get("schema") == "provenance":
            results = [f["path"] for f in meta["figures"]] + [path]
            inputs = [n["path"] for n in meta["inputs"]]
            params = {**meta.get("params", {}), "config_hash": meta.get("config_hash"),
                      "pipeline_hash": meta.get("pipeline_hash")}
        else:
            results, inputs = [path], sorted(meta.get("inputs") or {})
            task = meta.get("task")
            params = {**(meta.get("params") or {}), "seed": meta.get("seed"), "backend": meta.get("backend"),
                      "code_version": meta.get("code_version"),
                      **({"task": task} if task is not None else {})}
        g.action(rule, results, inputs, {k: v for k, v in params.items() if v is not None or k in meta.get("params", {})})
    for path in outputs:
        g.file(path)

    configs = []
    for i, c in enumerate(map(str, config_files)):
        if Path(c).is_absolute() and Path(c).resolve().is_relative_to(root):  # Snakemake's absolute path
            c = Path(c).resolve().relative_to(root).as_posix()
        name = c if _inside(c) and not c.startswith(output_dir.rstrip("/") + "/") else f"config/given/{i}-{Path(c).name}"
        configs.append(g.file(name, Path(c) if Path(c).is_absolute() else root / c, member=True,
                              extra={"description": f"config file {c}, as the run read it"}))
    run = "#run"
    crate.add_action(workflow, identifier=run, properties={
        "@type": "CreateAction", "name": "snakemake all",
        "description": "the run of the workflow that made these figures",
        "object": configs + g.params(run, {f"--config {k}": v for k, v in (overrides or {}).items()}),
        "result": [{"@id": g.ids[p]} for p in outputs]})
    tools = sorted(i for i in (e.id for e in crate.get_entities()) if i.startswith("#rule/"))
    workflow["hasPart"] = [{"@id": t} for t in tools]  # the tools it orchestrates: its rules
    workflow["step"] = [{"@id": "#step/" + t.removeprefix("#rule/")} for t in tools]
    if crate.get("#software/snakemake") is None:  # sidecars without package versions
        crate.add_jsonld({"@id": "#software/snakemake", "@type": "SoftwareApplication", "name": "snakemake"})
    crate.add_jsonld({"@id": "#organize", "@type": "OrganizeAction", "name": "Snakemake's scheduling of the run",
                      "instrument": {"@id": "#software/snakemake"}, "result": {"@id": run}, "object": g.controls})
    root_ds = crate.root_dataset
    root_ds.append_to("mentions", crate.get(run))
    root_ds.append_to("mentions", crate.get("#organize"))
    root_ds["name"] = f"reuse run {output_dir}"
    root_ds["description"] = ("The figures and claims of one run of the reuse workflow (Reusing Motor Commands "
                              "to Learn Object Interaction), with every stage that made them.")
    root_ds["license"] = {"@id": LICENSE}
    root_ds["datePublished"] = run_date(versions, repo)
    for ident, (name, version) in PROFILES.items():
        crate.add_jsonld({"@id": ident, "@type": "CreativeWork", "name": name, "version": version})
        root_ds.append_to("conformsTo", crate.get(ident))
    write_zip(out, crate.metadata.generate(), g.members)


def write_zip(out, metadata: dict, members: dict) -> None:
    """The metadata first, then the members in name order (a folder's name ends in /), each with
    one fixed time and mode."""
    def info(name):
        zi = zipfile.ZipInfo(name, ZIP_TIME)
        zi.compress_type, zi.create_system, zi.external_attr = zipfile.ZIP_DEFLATED, 3, 0o100644 << 16
        if name.endswith("/"):
            zi.compress_type, zi.external_attr = zipfile.ZIP_STORED, (0o40755 << 16) | 0x10
        return zi

    Path(out).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out, suffix=".zip") as tmp, zipfile.ZipFile(tmp, "w") as zf:
        zf.writestr(info(METADATA), json.dumps(metadata, indent=1, ensure_ascii=False) + "\n")
        for name in sorted(members):
            if members[name] is None:
                zf.writestr(info(name), b"")
                continue
            with open(members[name], "rb") as src, zf.open(info(name), "w", force_zip64=True) as dst:
                shutil.copyfileobj(src, dst)

# Publishing a run (docs/workflow.md, "Publishing a run"): `snakemake -j2 publish` writes the run's
# Workflow Run RO-Crate, <output_dir>/publish/<name>.crate.zip. Not part of `all`.

from reuse.publish.build import crate_path  # noqa: E402


rule publish:
    input:
        outputs=L.figures(),
        lineage=E.lineage(),
        configs=_FILES + list(workflow.overwrite_configfiles),
    output:
        crate=crate_path(L.root),
    log:
        L.log("publish", "crate"),
    localrule: True
    conda:
        "../envs/reuse.yaml"
    params:
        repo=str(REPO),
        output_dir=lambda w: L.root,
        with_data=config["publish_with_data"],
        overrides=dict(workflow.config_settings.config),
    script:
        "../scripts/publish.py"

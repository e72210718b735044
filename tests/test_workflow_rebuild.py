"""A deleted intermediate file is rebuilt by `snakemake all`, with what depends on it: Snakemake
itself rebuilds a missing file only when a job reading it runs, so a bins file deleted under
up-to-date REUSE runs stayed missing, and the next figure redrawn failed on its provenance."""

from tests.workflow_support import dry_run_jobs, parquet_content, snakemake

BINS = "data/tiny/transfer/cube/rep0.parquet"


def test_deleted_bins_file_is_rebuilt_with_what_reads_it(tiny_run, tmp_path):
    wd = tiny_run.copy(tmp_path / "work")
    table, meta = parquet_content(wd / BINS)
    meta.pop("code_version")  # the checkout's commit, not the bins' content
    (wd / BINS).unlink()

    jobs = dry_run_jobs(wd)
    assert f"transfer_bins:{BINS}" in jobs
    # the REUSE runs that read these bins, their evaluations and the figures over them
    assert {"reuse_babbling:data/tiny/reuse/cube-ball/rep0.parquet", "reuse_babbling:data/tiny/reuse/cube-cube2/rep0.parquet",
            "evaluate_reuse:data/tiny/evaluate/reuse/cube-ball/rep0.parquet", "fig5:data/tiny/plots/fig5_error.png"} <= jobs
    assert not any(j.startswith(("explore:", "transfer_bins:data/tiny/transfer/ball")) for j in jobs)

    snakemake(wd, "-j2", "all")
    again, meta_again = parquet_content(wd / BINS)
    meta_again.pop("code_version")
    assert again.equals(table) and meta_again == meta  # the same bins again
    assert dry_run_jobs(wd) == set()

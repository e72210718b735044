"""`snakemake --report` shows the run of the config it is given, or refuses in one line: a config
whose figures are missing, or were drawn under another config, never gives a page of the wrong
run. A run smaller than the paper's says so at the top of the landing page."""

import shutil
import subprocess
import sys

import pytest

from tests.workflow_support import SNAKEFILE, configfiles


def _report(workdir, out, *configs):
    """`snakemake --report OUT` as a user types it: only the --configfile files given (none: config.yaml alone)."""
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(workdir), "--report", str(out)]
    if configs:
        cmd += ["--configfile", *configs]
    return subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=600)


def _refusal(proc) -> str:
    text = proc.stdout + proc.stderr
    lines = [ln for ln in text.splitlines() if ln.startswith("report error:")]
    assert proc.returncode != 0 and "Traceback" not in text, text[-3000:]
    assert len(lines) == 1, text[-3000:]
    return lines[0]


def test_report_without_the_runs_configfile_is_refused(tiny_run, tmp_path):
    out = tmp_path / "report.html"
    line = _refusal(_report(tiny_run.path, out))
    assert "data/plots/fig4_reused_command.provenance.json is missing" in line
    assert "--configfile" in line and "config/config.yaml" in line
    assert not out.exists()


def test_report_over_another_configs_figures_is_refused(tiny_run, tmp_path):
    """The tiny run's files where the default config's would be: figures of 2 runs of 60 interactions
    under a config of 10 runs of 1000 are refused, not shown beside the wrong numbers."""
    wd = tmp_path / "work"
    shutil.copytree(tiny_run.path / "config", wd / "config")
    shutil.copytree(tiny_run.path / "data/tiny", wd / "data")
    line = _refusal(_report(wd, tmp_path / "report.html"))
    assert "was drawn under another config" in line and "data/plots/" in line


def test_report_of_the_run_names_its_config_and_its_scale(tiny_run, tmp_path):
    out = tmp_path / "report.html"
    proc = _report(tiny_run.path, out, *configfiles(tiny_run.path))
    assert proc.returncode == 0, proc.stderr[-3000:]
    html = out.read_text()
    assert "Built from config/config.yaml config/tiny.yaml; outputs under data/tiny/." in html
    assert "A run smaller than the paper&#x27;s: 2 repetitions of 60 interactions" in html or \
        "A run smaller than the paper's: 2 repetitions of 60 interactions" in html
    assert "2 repetitions of 60\ninteractions" in html or "2 repetitions of 60 interactions" in html


@pytest.mark.parametrize("cfg, small", [({"repetitions": 10, "interactions": 1000}, False),
                                        ({"repetitions": 10, "interactions": 999}, True),
                                        ({"repetitions": 9, "interactions": 5000}, True)])
def test_the_banner_compares_with_the_papers_scale(cfg, small):
    from reuse.workflow import report as wfreport

    notes = wfreport.banner({**cfg, "output_dir": "data"}, "config/config.yaml")
    assert notes[0] == "Built from config/config.yaml; outputs under data/."
    assert (len(notes) == 2) == small and wfreport.paper_scale() == (10, 1000)


def test_only_a_report_invocation_is_checked():
    from reuse.workflow import report as wfreport

    assert wfreport.building_report(["snakemake", "--report", "x.html"])
    assert wfreport.building_report(["snakemake", "--report=x.html"])
    assert not wfreport.building_report(["snakemake", "-j2", "all", "--report-stylesheet", "s.css"])

"""`--config KEY=VALUE` for every key of the config, as Snakemake's own parser reads it: accepted,
or refused in one line by our loader naming `--config`; the interaction budget is `interactions`
(an old config's `n` is refused with the new name); each config writes under its own folder."""

import re

import pytest
import yaml
from snakemake.cli import parse_config

from reuse.errors import ConfigError
from reuse.workflow import config as wfconfig
from tests.workflow_support import REPO, make_workdir, snakemake

SCHEMA = yaml.safe_load((REPO / "workflow/schemas/config.schema.yaml").read_text())
BASE = [REPO / "config/config.yaml", REPO / "config/tiny.yaml"]
TOP = list(SCHEMA["properties"])
TINY, _ = wfconfig.load(BASE)


def _entry(key, value) -> str:
    """A `--config` entry as a user types it: the value as one line of YAML."""
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    return f"{key}={text.removesuffix('...').strip()}"


def _load(*entries):
    return wfconfig.load(BASE, parse_config(list(entries)))[0]


@pytest.mark.parametrize("key", TOP)
def test_every_top_level_key_is_set_from_the_command_line(key):
    """Each key with the tiny config's own value: Snakemake's parser takes it and the config is unchanged."""
    assert _load(_entry(key, TINY[key])) == TINY


@pytest.mark.parametrize("key", TOP)
def test_a_wrong_value_of_every_key_is_one_line_naming_config(key):
    wrong = "x" if not isinstance(TINY[key], str) else "/"
    with pytest.raises(ConfigError) as exc:
        _load(f"{key}={wrong}")
    line = str(exc.value)
    assert "\n" not in line and line.startswith(f"--config: key '{key}"), line


def test_a_replaced_list_is_blamed_on_config_not_on_the_file_it_replaces():
    with pytest.raises(ConfigError, match=r"^--config: key 'pairs\.0\.target': unknown task 'sphere'"):
        _load("pairs=[{source: cube, target: sphere}]")
    with pytest.raises(ConfigError, match=r"^--config: key 'plots\.early_window': \[20, 70\] must satisfy"):
        _load("plots={early_window: [20, 70]}")


def test_interactions_from_the_command_line():
    cfg = _load("interactions=80")
    assert cfg["interactions"] == 80 and "n" not in cfg
    # the key at fault is K_boot, set in tiny.yaml, and the message says which budget it exceeds
    with pytest.raises(ConfigError, match=r"^config/tiny\.yaml:\d+: key 'explore.k_boot': 20 exceeds interactions = 10$"):
        _load("interactions=10")


def test_an_old_config_with_n_names_the_file_line_and_new_key(tmp_path):
    old = tmp_path / "x.yaml"
    old.write_text("repetitions: 2\n\nn: 60\n")
    with pytest.raises(ConfigError) as exc:
        wfconfig.load(BASE + [old])
    assert str(exc.value) == f"{wfconfig._display(old)}:3: key 'n' is now 'interactions'"


def test_each_shipped_config_has_its_own_output_folder():
    stacks = {"default": [], "tiny": ["tiny.yaml"], "hardware-analogue": ["hardware-analogue.yaml"],
              "tiny-hardware-analogue": ["hardware-analogue.yaml", "tiny-hardware-analogue.yaml"]}
    dirs = {name: wfconfig.load([REPO / "config/config.yaml"] + [REPO / "config" / f for f in files])[0]["output_dir"]
            for name, files in stacks.items()}
    assert len(set(dirs.values())) == len(dirs), dirs
    assert dirs["tiny"] == "data/tiny"


def test_snakemake_takes_interactions_and_every_key_in_one_dry_run(tmp_path):
    """A real dry run: `interactions=80` reaches EXPLORE's command line, every other key given too."""
    wd = make_workdir(tmp_path)
    entries = [_entry(k, TINY[k]) for k in TOP if k != "interactions"] + ["interactions=80"]
    proc = snakemake(wd, "-n", "-p", "--config", *entries)
    text = proc.stdout + proc.stderr
    assert "Traceback" not in text
    assert re.search(r"reuse explore .*--n 80 ", text), text[-2000:]
    assert "--n 60 " not in text


def test_snakemake_says_config_for_a_bad_value_without_a_traceback(tmp_path):
    wd = make_workdir(tmp_path)
    proc = snakemake(wd, "-n", "--config", "pairs=[{source: cube, target: sphere}]", check=False)
    text = proc.stdout + proc.stderr
    lines = [ln for ln in text.splitlines() if ln.startswith("config error:")]
    assert proc.returncode != 0 and "Traceback" not in text
    assert len(lines) == 1 and lines[0].startswith("config error: --config: key 'pairs.0.target': unknown task"), text

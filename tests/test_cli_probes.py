"""Every console script turns bad input into one line on stderr and exit 2, writing nothing (docs/probes.md)."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cli_probes  # noqa: E402  (the probe list, shared with the script that writes docs/probes.md)


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    return cli_probes.run_all(tmp_path_factory.mktemp("probes"))


def test_every_console_script_is_probed():
    probed = {p.command for p in cli_probes.PROBES}
    assert probed == set(cli_probes.entry_points())


def test_every_bad_input_is_one_line_and_exit_2_and_writes_nothing(outcomes):
    bad = [
        f"{o.probe.command} ({o.probe.what}): exit {o.code}, wrote {o.wrote}, stderr {o.message[:400]!r}"
        for o in outcomes
        if not cli_probes.ok(o)
    ]
    assert not bad, "\n".join(bad)
    assert not any(o.code == 0 for o in outcomes)


def test_messages_name_what_was_wrong(outcomes):
    by_what = {(o.probe.command, o.probe.what): o.message for o in outcomes}
    assert "num_grasp" in by_what[("fgc-sim-eval", "misspelt --policy-arg key")]
    assert "truncated.pt" in by_what[("fgc-sim-eval", "truncated checkpoint")]
    assert "object 5" in by_what[("fgc-sim-eval", "--objects-dir with a corrupt mesh")]
    assert "not empty" in by_what[("fgc-sim-eval", "--out not empty (no --overwrite)")]
    assert "snapshot_every" in by_what[("fgc-sim-train", "negative --snapshot-every")]
    assert "score_rank_temperature" in by_what[("fgc-sim-train", "zero --score-rank-temperature")]
    assert "--real-objects" in by_what[("fgc-sim-dataset", "--scan-variants without --real-objects")]
    assert "clutter-9" in by_what[("fgc-sim-scene", "unknown scene")]
    assert "another network configuration" in by_what[("fgc-sim-eval", "ensemble of checkpoints of two configurations")]
    assert "records.jsonl" in by_what[("fgc-sim-eval", "--resume of a folder without records.jsonl")]


def test_probe_table_in_the_docs_lists_every_probe():
    text = (cli_probes.ROOT / "docs" / "probes.md").read_text()
    for probe in cli_probes.PROBES:
        what = probe.what.replace("|", "\\|")
        assert f"| `{probe.command}` | {what} |" in text, probe.what


def test_cli_defaults_match_the_configs_they_mirror():
    """train / dataset keep their defaults beside the parser (fast --help); they must equal the configs'."""
    from fgc_sim.cli import ap, dataset, train
    from fgc_sim.data.generate import SPLITS, DatasetConfig
    from fgc_sim.evaluation.ap import SPLITS as AP_SPLITS
    from fgc_sim.training.trainer import TrainConfig

    assert set(train.FLAG_HELP) <= {f.name for f in fields(TrainConfig)}  # every train flag is a config field
    defaults = DatasetConfig()
    assert set(dataset.CONFIG_FLAGS) == {f.name for f in fields(DatasetConfig)}
    assert {k: v for k, (v, _) in dataset.CONFIG_FLAGS.items()} == {
        f.name: getattr(defaults, f.name) for f in fields(DatasetConfig)
    }
    assert dataset.SPLITS == tuple(SPLITS) and ap.SPLITS == tuple(AP_SPLITS)
    from fgc_sim.cli.validate_labels import SINGLE_OBJECTS
    from fgc_sim.sim.objects import SINGLE_OBJECT_IDS

    assert SINGLE_OBJECTS == tuple(SINGLE_OBJECT_IDS)


#: fgc-sim-train builds its flags from TrainConfig, which lives beside the torch trainer (its --help imports torch).
FAST_HELP = {
    "fgc-sim-eval": "fgc_sim.cli.eval",
    "fgc-sim-ap": "fgc_sim.cli.ap",
    "fgc-sim-dataset": "fgc_sim.cli.dataset",
    "fgc-sim-label": "fgc_sim.cli.label",
}


@pytest.mark.parametrize("script", sorted(FAST_HELP))
def test_help_is_fast_plain_and_shows_defaults(script):
    """--help parses before any heavy import (no torch), has no reST markup, and says the defaults."""
    module = FAST_HELP[script]
    code = (
        f"import sys, runpy; sys.argv = [{script!r}, '--help']\n"
        f"try:\n    runpy.run_module({module!r}, run_name='__main__')\n"
        "except SystemExit:\n    pass\n"
        "print('TORCH' if 'torch' in sys.modules else 'NO-TORCH', file=sys.stderr)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cli_probes.ROOT, check=True)
    assert "NO-TORCH" in done.stderr, "--help imported torch"
    assert "``" not in done.stdout and "(default:" in done.stdout and "--version" in done.stdout


def test_every_flag_of_every_command_is_explained_without_markup():
    import importlib
    import tomllib

    scripts = tomllib.loads((cli_probes.ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    for name, target in scripts.items():
        parser = importlib.import_module(target.partition(":")[0]).build_parser()
        assert parser.prog == name
        assert all(a.help for a in parser._actions), f"{name}: a flag without help"
        text = parser.format_help()
        assert "`" not in text and "--version" in text, name

"""Configs compose from presets (configs/trainer/, configs/data/, configs/model/) through a
`defaults:` list, and the quickstart and paper configs rewritten on them resolve to exactly
what they resolved to before (their earlier self-contained files are kept in
tests/data/configs_before/)."""

from pathlib import Path

import pytest
import yaml

from nope_pl.errors import NopeError
from nope_pl.lit.cli import expand_config_defaults, run_lightning_cli

ROOT = Path(__file__).parents[1]
BEFORE = Path(__file__).parent / "data" / "configs_before"


def _resolved(capsys, *configs: Path) -> dict:
    args = ["fit", *[a for c in configs for a in ("--config", str(c))], "--print_config"]
    with pytest.raises(SystemExit):
        run_lightning_cli(args)
    resolved = yaml.safe_load(capsys.readouterr().out)
    resolved.pop("defaults", None)
    return resolved


@pytest.mark.parametrize("name", ["quickstart.yaml", "paper.yaml"])
def test_the_rewritten_config_resolves_as_before(capsys, name):
    assert "defaults" in yaml.safe_load((ROOT / "configs" / name).read_text())
    assert _resolved(capsys, ROOT / "configs" / name) == _resolved(capsys, BEFORE / name)


def test_a_device_preset_overrides_only_the_device(capsys):
    base = _resolved(capsys, ROOT / "configs" / "quickstart.yaml")
    gpu = _resolved(capsys, ROOT / "configs" / "quickstart.yaml", ROOT / "configs/trainer/gpu.yaml")
    changed = {k for k in base["trainer"] if base["trainer"][k] != gpu["trainer"][k]}
    assert changed == {"accelerator", "precision"}
    assert gpu["trainer"]["precision"] == "bf16-mixed" and base["model"] == gpu["model"]


def test_defaults_expand_in_order_and_presets_can_have_their_own(tmp_path):
    (tmp_path / "a.yaml").write_text("trainer: {max_steps: 1}\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.yaml").write_text("defaults: [../a.yaml]\ntrainer: {max_steps: 2}\n")
    (tmp_path / "exp.yaml").write_text("defaults: [sub/b.yaml]\ntrainer: {max_steps: 3}\n")
    argv = expand_config_defaults(["fit", "--config", str(tmp_path / "exp.yaml"), "--x", "1"])
    configs = [argv[i + 1] for i, a in enumerate(argv) if a == "--config"]
    assert [Path(c).name for c in configs] == ["a.yaml", "b.yaml", "exp.yaml"]
    assert argv[-2:] == ["--x", "1"]


def test_a_missing_or_cyclic_default_is_named(tmp_path):
    (tmp_path / "exp.yaml").write_text("defaults: [nope.yaml]\n")
    with pytest.raises(NopeError, match="'nope.yaml' not found"):
        expand_config_defaults(["fit", "--config", str(tmp_path / "exp.yaml")])
    (tmp_path / "x.yaml").write_text("defaults: [y.yaml]\n")
    (tmp_path / "y.yaml").write_text("defaults: [x.yaml]\n")
    with pytest.raises(NopeError, match="cycle"):
        expand_config_defaults(["fit", "--config", str(tmp_path / "x.yaml")])

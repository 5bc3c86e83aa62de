"""Every shipped config composes and runs one training + validation batch (fast_dev_run).

Configs are run as a user would (``python -m nope_pl fit --config ...``) with overrides that
point the data at a tiny on-disk dataset and swap weights that need a network (the SD VAE)
or a GPU for small local stand-ins. A broken class path or argument name fails here.
"""

import json
from pathlib import Path

import pytest
import yaml
from fake_data import write_fake_split, write_tiny_autoencoder

from nope_pl.cli import main

CONFIG_DIR = Path(__file__).parents[1] / "configs"
_YAMLS = sorted(CONFIG_DIR.rglob("*.yaml"))


def _composed(path: Path) -> dict:
    """The file's top-level entries over those of its `defaults:` presets (shallow)."""
    data = yaml.safe_load(path.read_text()) or {}
    merged: dict = {}
    for preset in data.get("defaults") or []:
        merged.update(_composed(path.parent / preset))
    merged.update({k: v for k, v in data.items() if k != "defaults"})
    return merged


#: runnable configs: a model and a trainer (their own or from presets); presets alone are not
ALL_CONFIGS = [p for p in _YAMLS if _composed(p).get("model") is not None
               and _composed(p).get("trainer") is not None
               and not p.read_text().startswith("# base: ")]
#: experiment overlays: a `# base: configs/X.yaml` line names the config they are composed on
#: (`fit --config BASE --config OVERLAY`); they state only what differs
OVERLAYS = [p for p in _YAMLS if p.read_text().startswith("# base: ")]


def _bases_of(overlay: Path) -> list[Path]:
    """The configs an overlay is composed on, in order (``# base: A.yaml + B.yaml``)."""
    line = overlay.read_text().splitlines()[0].removeprefix("# base: ")
    return [CONFIG_DIR.parent / part.strip() for part in line.split(" + ")]


def _is_prior(path: Path) -> bool:
    return _composed(path)["model"]["class_path"].endswith("PriorBaselineModule")


CONFIGS = [p for p in ALL_CONFIGS if not _is_prior(p)]  # trainable: fit one batch
PRIOR_CONFIGS = [p for p in ALL_CONFIGS if _is_prior(p)]  # nothing to train: test


def test_configs_are_found():
    names = {p.name for p in CONFIGS}
    assert {"quickstart.yaml", "paper.yaml", "pizza_quickstart.yaml", "pizza_paper.yaml",
            "nope_small_kl.yaml"} <= names
    assert {p.name for p in PRIOR_CONFIGS} == {"prior_quickstart.yaml"}


def _configs_to_run():
    runs = [(c,) for c in CONFIGS]
    runs += [(*_bases_of(o), o) for o in OVERLAYS]
    return runs


@pytest.mark.parametrize("configs", _configs_to_run(),
                         ids=lambda ps: "+".join(str(p.relative_to(p.parents[1])) for p in ps))
def test_config_runs_one_batch(configs, fake_dataset, tmp_path):
    config = configs[0]
    cfg = _composed(config)
    model_class = cfg["model"]["class_path"]
    overrides = [
        "--trainer.fast_dev_run=1", "--trainer.accelerator=cpu", "--trainer.devices=1",
        "--trainer.strategy=auto", "--trainer.num_nodes=1", "--trainer.precision=32-true",
        f"--trainer.default_root_dir={tmp_path / 'run'}",
        f"--data.init_args.root={fake_dataset}", "--data.init_args.render=null",
        "--data.init_args.image_size=32", "--data.init_args.num_workers=0",
    ]
    if model_class.endswith("NopeModule"):
        ae = write_tiny_autoencoder(tmp_path / "ae")
        overrides += [f"--model.init_args.encoder={ae}", "--model.init_args.encoder_subfolder=null",
                      "--model.init_args.val_template_level=0", "--model.init_args.unet.latent_size=16"]
        # the paper config's bank_dtype is auto: float32 on a CPU without native bfloat16 (in
        # bfloat16 there its one validation batch took 20+ minutes)
    if model_class.endswith("PizzaModule"):
        overrides += ["--model.init_args.backbone_weights_path=null"]
    config_args = [arg for c in configs for arg in ("--config", str(c))]
    layers = [yaml.safe_load(c.read_text()) or {} for c in configs]
    if any("extra_train_roots" in (layer.get("data") or {}).get("init_args", {}) for layer in layers):
        extra = tmp_path / "extra"  # stands in for a render of real meshes
        write_fake_split(extra, "train", [("n00000001", "duck")], seed=5)
        overrides += [f"--data.init_args.extra_train_roots=[{extra}]"]
    # augmentation (data.augment), where a config has it, runs on the batch as configured
    rc = main(["fit", *config_args, *overrides])
    assert rc == 0


def test_overlays_name_an_existing_base():
    assert OVERLAYS, "the scaling study's overlays are found"
    for overlay in OVERLAYS:
        assert all(base.is_file() for base in _bases_of(overlay)), overlay


def test_test_subcommand_reloads_a_fit_checkpoint(fake_dataset, tmp_path):
    """`fit` then `test --ckpt_path` through the CLI: the checkpoint's hyperparameters must
    parse back (LightningCLI re-reads them) and Table 1 is written."""
    ae = write_tiny_autoencoder(tmp_path / "ae")
    config = Path(__file__).parents[1] / "configs" / "quickstart.yaml"
    common = [
        "--trainer.accelerator=cpu", f"--trainer.default_root_dir={tmp_path / 'run'}",
        "--trainer.logger=lightning.pytorch.loggers.CSVLogger",
        f"--trainer.logger.init_args.save_dir={tmp_path / 'logs'}",
        f"--data.init_args.root={fake_dataset}", "--data.init_args.render=null",
        "--data.init_args.image_size=32", f"--model.init_args.encoder={ae}",
        "--model.init_args.unet.base_channels=8", "--model.init_args.unet.pose_embed_dim=16",
        "--model.init_args.test_template_level=0", "--model.init_args.test_settings=[benchmark]",
    ]
    assert main(["fit", "--config", str(config), "--trainer.max_steps=2",
                 "--trainer.val_check_interval=2", *common]) == 0
    ckpt = next((tmp_path / "logs").rglob("best.ckpt"))
    assert main(["test", "--config", str(config), f"--ckpt_path={ckpt}", *common]) == 0
    results = next((tmp_path / "logs").rglob("results.md"))
    assert results.read_text().count("top1 acc30") == 1
    assert "setting: benchmark" in results.read_text()
    # evaluation options on the command line win over the checkpoint's hyperparameters
    # (LightningCLI alone would rebuild the model with the checkpoint's test_settings)
    logs = tmp_path / "logs_override"
    override = [a.replace(str(tmp_path / "logs"), str(logs)) for a in common
                if not a.startswith("--model.init_args.test_settings")]
    assert main(["test", "--config", str(config), f"--ckpt_path={ckpt}", *override,
                 "--model.init_args.test_settings=[reference_frame_hint]", "--model.init_args.two_way=3"]) == 0
    text = next(logs.rglob("results.md")).read_text()
    assert "setting: reference_frame_hint" in text and "setting: benchmark" not in text
    # and the tables say which options made them
    assert "two_way 3" in text and "test_settings ['reference_frame_hint']" in text
    assert json.loads(next(logs.rglob("results.json")).read_text())["evaluation"]["two_way"] == 3


@pytest.mark.parametrize("kind", ["identity", "random_template"])
@pytest.mark.parametrize("config", PRIOR_CONFIGS, ids=lambda p: p.name)
def test_prior_config_runs_test_without_checkpoint(config, kind, fake_dataset, tmp_path):
    overrides = [
        f"--trainer.default_root_dir={tmp_path / 'run'}",
        "--trainer.logger=lightning.pytorch.loggers.CSVLogger",
        f"--trainer.logger.init_args.save_dir={tmp_path / 'logs'}",
        f"--data.init_args.root={fake_dataset}", "--data.init_args.render=null",
        "--data.init_args.image_size=32", f"--model.init_args.kind={kind}",
        "--model.init_args.template_level=0",
    ]
    assert main(["test", "--config", str(config), *overrides]) == 0
    results = next((tmp_path / "logs").rglob("results.md")).read_text()
    assert f"setting: {kind}" in results and results.count("top1 acc30") == 1

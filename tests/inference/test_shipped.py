"""Models shipped in the package, loaded by name: float16 weights in safetensors (no code can
run from them), read wherever a checkpoint is taken (``pose --ckpt NAME``, the Python API,
``test --ckpt_path NAME``), and usable as a fine-tuning start (``init_weights``)."""

from __future__ import annotations

import json

import pytest
import torch
from fake_data import tiny_unet_config

from nope_pl.errors import CheckpointError
from nope_pl.inference import shipped
from nope_pl.inference.checkpoint import read_checkpoint
from nope_pl.lit.nope import NopeModule

TINY_EVAL = """\
trainer:
  accelerator: cpu
  devices: 1
  default_root_dir: {out}
  logger: false
  enable_progress_bar: false
  callbacks:
    - class_path: nope_pl.lit.callbacks.ResultsWriter
model:
  class_path: nope_pl.lit.nope.NopeModule
  init_args: {{test_template_level: 0, test_settings: [benchmark]}}
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args: {{root: {root}, image_size: 16, eval_batch_size: 25, serve_images: false}}
"""


@pytest.fixture
def shipped_tiny(tiny_ckpt, tiny_dataset, tmp_path, monkeypatch):
    """The tiny checkpoint shipped as ``tiny_model`` in a temporary models folder."""
    monkeypatch.setattr(shipped, "MODELS_DIR", tmp_path / "models")
    monkeypatch.setenv("NOPE_PL_CACHE", str(tmp_path / "cache"))
    eval_yaml = TINY_EVAL.format(out=tmp_path / "eval_run", root=tiny_dataset)
    shipped.export_shipped_model(tiny_ckpt, "tiny_model", {"command": "test fixture"}, eval_yaml,
                                 figures={"note": "meaningless"})
    return "tiny_model"


def test_a_shipped_model_is_float16_safetensors_with_its_metadata(shipped_tiny):
    from safetensors.torch import load_file

    folder = shipped.shipped_dir(shipped_tiny)
    weights = load_file(str(folder / "weights.safetensors"))
    assert weights and all(v.dtype == torch.float16 for v in weights.values())
    assert not any(k.startswith("encoder.") for k in weights)  # referenced, not stored
    meta = json.loads((folder / "model.json").read_text())
    assert meta["nope_pl_encoder"]["fingerprint"] and meta["recipe"]["command"] == "test fixture"
    assert shipped.shipped_names() == [shipped_tiny] and shipped.is_shipped(shipped_tiny)


def test_read_by_name_gives_the_float16_rounded_model(shipped_tiny, tiny_ckpt):
    original = read_checkpoint(tiny_ckpt).build(NopeModule)
    by_name = read_checkpoint(shipped_tiny).build(NopeModule)
    for key, value in original.unet.state_dict().items():
        assert torch.equal(by_name.unet.state_dict()[key], value.half().float()), key
    ref = torch.randn(2, 4, 8, 8)
    R = torch.eye(3).expand(2, 3, 3)
    with torch.no_grad():
        a, b = original.unet(ref, R), by_name.unet(ref, R)
    assert torch.allclose(a, b, atol=5e-2)  # float16 rounding only


def test_an_unknown_name_lists_the_shipped_models(shipped_tiny):
    with pytest.raises(CheckpointError, match="tiny_model"):
        read_checkpoint("no_such_model", "--ckpt")


def test_materialize_writes_one_lightning_file_once(shipped_tiny):
    path = shipped.materialize(shipped_tiny)
    mtime = path.stat().st_mtime_ns
    assert shipped.materialize(shipped_tiny) == path and path.stat().st_mtime_ns == mtime
    again = read_checkpoint(path)
    by_name = read_checkpoint(shipped_tiny)
    assert again.class_path == by_name.class_path
    assert all(torch.equal(again.state_dict[k], v) for k, v in by_name.state_dict.items())


def test_cli_test_takes_a_shipped_name_and_its_own_config(shipped_tiny, tmp_path):
    from nope_pl.lit.cli import run_lightning_cli

    run_lightning_cli(["test", "--ckpt_path", shipped_tiny])
    results = json.loads((tmp_path / "eval_run" / "results.json").read_text())
    assert results["settings"]["benchmark"]["unseen"]["overall"]["top1"]["count"] == 50


def test_fit_refuses_to_resume_a_shipped_model(shipped_tiny):
    from nope_pl.lit.cli import run_lightning_cli

    with pytest.raises(CheckpointError, match="init_weights"):
        run_lightning_cli(["fit", "--ckpt_path", shipped_tiny])


def test_init_weights_starts_from_a_shipped_models_unet(shipped_tiny, tiny_ckpt):
    model = NopeModule(unet=tiny_unet_config(), init_weights=shipped_tiny)
    # the fake VAE of the fixture is not the embedded one: only the U-Net is copied
    model.load_unet_weights(shipped_tiny)
    by_name = read_checkpoint(shipped_tiny).build(NopeModule)
    for key, value in by_name.unet.state_dict().items():
        assert torch.equal(model.unet.state_dict()[key], value), key
    other = NopeModule(unet={**tiny_unet_config().__dict__, "base_channels": 8})
    with pytest.raises(CheckpointError, match="does not fit"):
        other.load_unet_weights(shipped_tiny)


def test_building_from_a_checkpoint_does_not_reread_init_weights(shipped_tiny, tmp_path):
    ckpt = read_checkpoint(shipped_tiny)
    hp = {**ckpt.hyper_parameters, "init_weights": str(tmp_path / "gone.ckpt")}
    model = type(ckpt)(ckpt.path, ckpt.class_path, hp, ckpt.datamodule_hyper_parameters,
                       ckpt.state_dict, extra=ckpt.extra).build(NopeModule)
    assert model.init_weights is None


def test_building_from_a_checkpoint_ranks_by_tests_default_not_a_stored_two_way(shipped_tiny):
    """``two_way`` is how ``test`` ranks, not a property of the weights: the 0 that checkpoints
    before 2026-12-20 store (the default then) is not read back; an override still is."""
    from nope_pl.retrieval.two_way import DEFAULT_TWO_WAY

    ckpt = read_checkpoint(shipped_tiny)
    old = type(ckpt)(ckpt.path, ckpt.class_path, {**ckpt.hyper_parameters, "two_way": 0},
                     ckpt.datamodule_hyper_parameters, ckpt.state_dict, extra=ckpt.extra)
    assert old.build(NopeModule).two_way == DEFAULT_TWO_WAY == 40
    assert old.build(NopeModule, two_way=0).two_way == 0


# ------------------------------------------------------------------ the models in the package
SHIPPED = [name for name in ("nope_protocol", "nope_general") if name in shipped.shipped_names()]


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_model_loads_by_name_offline(name):
    folder = shipped.shipped_dir(name)
    assert (folder / "weights.safetensors").stat().st_size <= shipped.MAX_BYTES
    meta = json.loads((folder / "model.json").read_text())
    assert meta["recipe"]["command"] and meta["figures"]["table1"]["unseen_top1_acc30"] > 0
    model = read_checkpoint(name).build(NopeModule)
    assert model.encoder.fingerprint == meta["nope_pl_encoder"]["fingerprint"]
    assert (folder / "table1.md").is_file() and shipped.eval_config(name).is_file()


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_model_reproduces_its_pinned_table1_subset(name, tmp_path):
    """One unseen object per category (250 pairs, 337 templates), rendered here, ranked as
    the pinned figures were (their ``two_way`` and ``mirror_pair``).

    The counts of right answers must match the pinned ones; one pair per category may differ,
    for a floating-point near-tie between two templates on another CPU's float32 kernels.
    """
    pinned = json.loads((shipped.shipped_dir(name) / "model.json").read_text())["figures"]["pinned_subset"]
    # figures pinned before 2026-12-20: the forward ranking; before 2026-12-21: no mirrored pair
    subset = {"two_way": 0, "mirror_pair": False, **pinned["subset"]}
    got = shipped.pinned_subset_figures(name, tmp_path / "subset", two_way=subset["two_way"],
                                        mirror_pair=subset["mirror_pair"])
    assert got["subset"] == subset and got["pairs"] == pinned["pairs"]
    for category, correct in pinned["top1_correct30"].items():
        assert abs(got["top1_correct30"][category] - correct) <= 1, category


@pytest.mark.skipif("nope_general" not in shipped.shipped_names(), reason="default model not shipped")
def test_pose_without_ckpt_runs_the_default_model_offline(tiny_dataset, tmp_path):
    """Two images, nothing else: the shipped nope_general, the elevation estimated."""
    from nope_pl.cli import main
    from nope_pl.inference.shipped import DEFAULT_MODEL

    assert DEFAULT_MODEL == "nope_general"
    images = tiny_dataset / "unseen" / "images" / "000000"
    out = tmp_path / "out"
    rc = main(["pose", "--ref", str(images / "000000_ref.png"), "--query", str(images / "000001_query.png"),
               "--out", str(out), "--no-figure"])
    assert rc == 0
    record = json.loads((out / "pose.json").read_text())
    assert record["checkpoint"] == "nope_general"
    assert record["template_setting"] == "reference_frame_marginal"  # nothing known: the measured default
    assert len(record["ref_elevation"]["hypotheses"]) == 3
    assert record["ref_elevation"]["source"] == "estimated"
    assert record["ref_elevation"]["head"] == "general"  # the head nope_general is paired with
    assert record["bank_dtype"] in ("float32", "bfloat16")
    assert 0 <= record["ref_elevation"]["elevation_deg"] <= 90 and record["ref_elevation"]["std_deg"] > 0

"""PIZZA baseline: network shapes, rotation heads, top-k contract and a short training run."""

from __future__ import annotations

import json

import lightning.pytorch as pl
import pytest
import torch
from torch.utils.data import DataLoader, Dataset

from nope_pl.data.batch import PairBatch, collate_pairs
from nope_pl.data.datamodule import PairDataModule
from nope_pl.geometry import is_rotation
from nope_pl.lit.callbacks import ResultsWriter
from nope_pl.lit.pizza import PizzaModule
from nope_pl.lit.schedule import warmup_cosine_factor
from nope_pl.models.pizza import PizzaNet


@pytest.mark.parametrize("rotation_head", ["axis_angle", "6d"])
@pytest.mark.parametrize("size", [64, 256])
def test_pizza_net_predicts_rotations(rotation_head, size):
    net = PizzaNet(rotation_head=rotation_head).eval()
    ref, query = torch.rand(2, 2, 3, size, size)
    with torch.no_grad():
        R = net(ref, query)
    assert R.shape == (2, 3, 3)
    assert is_rotation(R, atol=1e-5).all()


@pytest.mark.parametrize("rotation_head", ["axis_angle", "6d"])
def test_untrained_head_starts_near_a_fixed_rotation(rotation_head):
    # Small last-layer weights: the first predictions sit near the identity (axis-angle) or
    # near the rotation with rows (e_x, e_y, e_z) (6D), not at random large angles.
    net = PizzaNet(rotation_head=rotation_head).eval()
    with torch.no_grad():
        R = net(*torch.rand(2, 3, 3, 64, 64))
    torch.testing.assert_close(R, torch.eye(3).expand(3, 3, 3), atol=0.05, rtol=0)


@pytest.mark.parametrize("rotation_head", ["axis_angle", "6d"])
def test_rotation_stays_float32_under_mixed_precision(rotation_head):
    net = PizzaNet(rotation_head=rotation_head).eval()
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        R = net(*torch.rand(2, 2, 3, 32, 32))
    assert R.dtype == torch.float32
    assert is_rotation(R, atol=1e-5).all()


def test_unknown_rotation_head_is_rejected():
    with pytest.raises(ValueError, match="rotation_head"):
        PizzaNet(rotation_head="quaternion")


def test_predict_topk_repeats_the_single_prediction(pair_batch):
    module = PizzaModule().eval()
    with torch.no_grad():
        prediction = module.predict_topk(pair_batch, 5, "default")
        R_top1 = module(pair_batch.ref_image, pair_batch.query_image)
    assert prediction.R_topk.shape == (4, 5, 3, 3) and prediction.scores.shape == (4, 5)
    torch.testing.assert_close(prediction.R_topk, R_top1.unsqueeze(1).expand(-1, 5, -1, -1))
    # hence its best-of-k errors are its top-1 error for every k
    errors = module.errors_deg(pair_batch, prediction)
    torch.testing.assert_close(errors, errors[:, :1].expand(-1, 5))


def test_batch_without_images_gives_a_clear_error(pair_batch):
    pair_batch.ref_image = pair_batch.query_image = None
    with pytest.raises(ValueError, match="serve_images"):
        PizzaModule().training_step(pair_batch, 0)


def test_warmup_then_cosine_schedule():
    assert warmup_cosine_factor(0, 4, 20, warmup_offset=1) == pytest.approx(0.2)
    assert warmup_cosine_factor(3, 4, 20, warmup_offset=1) == pytest.approx(0.8)
    assert warmup_cosine_factor(4, 4, 20, warmup_offset=1) == pytest.approx(1.0)
    assert warmup_cosine_factor(12, 4, 20, warmup_offset=1) == pytest.approx(0.5)
    assert warmup_cosine_factor(20, 4, 20, cosine=True, warmup_offset=1) == pytest.approx(0.0)
    assert warmup_cosine_factor(12, 4, 20, cosine=False, warmup_offset=1) == 1.0


class _FixedPairs(Dataset):
    """The same few pairs every epoch, one PairBatch record (no batch dimension) per item."""

    def __init__(self, batch: PairBatch) -> None:
        self.batch = batch

    def __len__(self) -> int:
        return len(self.batch)

    def __getitem__(self, i: int) -> PairBatch:
        return PairBatch(**{k: None if v is None else v[i] for k, v in vars(self.batch).items()})


class _LossRecorder(pl.Callback):
    def __init__(self) -> None:
        self.losses: list[float] = []

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        self.losses.append(float(outputs["loss"]))


def test_pizza_trains_and_loss_decreases(pair_batch_factory):
    pl.seed_everything(0, verbose=False)
    loader = DataLoader(
        _FixedPairs(pair_batch_factory(batch_size=4, image_size=32, seed=1)),
        batch_size=4,
        collate_fn=collate_pairs,
    )
    module = PizzaModule(lr=1e-3, warmup_steps=1, lr_schedule="constant")
    recorder = _LossRecorder()
    trainer = pl.Trainer(
        accelerator="cpu",
        max_steps=6,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        callbacks=[recorder],
    )
    trainer.fit(module, train_dataloaders=loader)
    losses = recorder.losses
    assert len(losses) == 6
    assert all(torch.isfinite(torch.tensor(losses)))
    assert losses[-1] < 0.8 * losses[0], losses


def test_fit_validate_test_on_the_datamodule_and_checkpoint_reload(fake_dataset, tmp_path):
    pl.seed_everything(0, verbose=False)
    dm = PairDataModule(
        root=str(fake_dataset), image_size=16, batch_size=8, eval_batch_size=25, serve_images=True
    )
    module = PizzaModule(hidden_dims=(64,), lr=1e-3, warmup_steps=2)
    trainer = pl.Trainer(
        accelerator="cpu",
        max_steps=4,
        val_check_interval=4,
        check_val_every_n_epoch=None,
        num_sanity_val_steps=0,
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        default_root_dir=tmp_path,
        callbacks=[ResultsWriter()],
    )
    trainer.fit(module, dm)
    assert set(module.last_val_results["default"]) == {"novel_instances", "unseen"}

    trainer.test(module, dm)
    results = json.loads((tmp_path / "results.json").read_text())
    unseen = results["settings"]["default"]["unseen"]["overall"]
    assert unseen["top1"]["count"] == 2 * 25  # 2 objects x 5 references x 5 queries
    assert unseen["top5"] == unseen["top1"]  # one hypothesis: top-k is top-1

    ckpt = tmp_path / "pizza.ckpt"
    trainer.save_checkpoint(ckpt)
    reloaded = PizzaModule.load_from_checkpoint(ckpt).eval()
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(5)])
    with torch.no_grad():
        a = module.eval().predict_topk(batch, 1).R_topk
        b = reloaded.predict_topk(batch, 1).R_topk
    torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_one_schedule_for_every_module():
    """NOPE and the autoencoder ramp from 1 / warmup and decay to min_lr_ratio (the same
    function, other arguments); the schedule the optimiser sees is that function."""
    from nope_pl.lit.schedule import warmup_cosine_scheduler

    assert warmup_cosine_factor(0, 4, 20) == pytest.approx(0.25)
    assert warmup_cosine_factor(20, 4, 20, min_ratio=0.1) == pytest.approx(0.1)
    opt = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=1.0)
    sched = warmup_cosine_scheduler(opt, 4, 20, min_ratio=0.1)["scheduler"]
    lrs = []
    for _ in range(20):
        lrs.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    assert lrs == pytest.approx([warmup_cosine_factor(s, 4, 20, min_ratio=0.1) for s in range(20)])

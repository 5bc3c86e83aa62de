"""End to end on tiny data: NOPE trains (loss goes down), checkpoints reload to identical
predictions, and ``test`` writes the paper's Table 1."""

import json

import lightning.pytorch as pl
import pytest
import torch
from fake_data import tiny_unet_config, write_tiny_autoencoder

from nope_pl.data.batch import collate_pairs
from nope_pl.data.datamodule import PairDataModule
from nope_pl.geometry import camera_polar_deg, camera_position_from_spherical, look_at
from nope_pl.lit.callbacks import ResultsWriter
from nope_pl.lit.nope import NopeModule


class LossRecorder(pl.Callback):
    def __init__(self):
        self.losses = []

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        self.losses.append(float(outputs["loss"]))


@pytest.fixture
def setup(fake_dataset, tmp_path):
    ae = write_tiny_autoencoder(tmp_path / "ae")
    dm = PairDataModule(root=str(fake_dataset), image_size=16, batch_size=16, eval_batch_size=25,
                        serve_images=False)
    model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), lr=2e-3, warmup_steps=5,
                       test_template_level=0, test_settings=["benchmark", "reference_frame"])
    return dm, model, tmp_path


def test_fit_reduces_loss_and_checkpoint_reloads_identically(setup):
    dm, model, tmp_path = setup
    torch.manual_seed(0)
    recorder = LossRecorder()
    trainer = pl.Trainer(max_steps=60, logger=False, enable_progress_bar=False,
                         default_root_dir=tmp_path, callbacks=[recorder],
                         val_check_interval=30, check_val_every_n_epoch=None,
                         num_sanity_val_steps=0, enable_model_summary=False)
    trainer.fit(model, dm)
    first, last = sum(recorder.losses[:10]) / 10, sum(recorder.losses[-10:]) / 10
    assert last < 0.7 * first, (first, last)
    assert "benchmark" in model.last_val_results

    ckpt = tmp_path / "m.ckpt"
    trainer.save_checkpoint(ckpt)
    reloaded = NopeModule.load_from_checkpoint(ckpt)
    dm.attach_latents(model.encoder, mirrored=model.reads_mirror("test"))  # test's ranking reads them
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(10)])
    model.eval()
    reloaded.eval()
    with torch.no_grad():
        a = model.predict_topk(batch, 5, "benchmark")
        b = reloaded.predict_topk(batch, 5, "benchmark")
    torch.testing.assert_close(a.R_topk, b.R_topk, rtol=0, atol=0)
    torch.testing.assert_close(a.scores, b.scores, rtol=0, atol=0)


def test_test_writes_table1_for_each_template_setting(setup):
    dm, model, tmp_path = setup
    trainer = pl.Trainer(logger=False, enable_progress_bar=False, default_root_dir=tmp_path,
                         callbacks=[ResultsWriter()], enable_model_summary=False)
    trainer.test(model, dm)
    results = json.loads((tmp_path / "results.json").read_text())
    assert set(results["settings"]) == {"benchmark", "reference_frame"}
    unseen = results["settings"]["benchmark"]["unseen"]
    assert set(unseen) >= {"bottle", "mug", "mean", "overall"}
    assert unseen["overall"]["top1"]["count"] == 2 * 25  # 2 objects x 5 refs x 5 queries
    md = (tmp_path / "results.md").read_text()
    assert "top1 acc30" in md and "top5 median" in md and "unseen mean" in md
    assert (tmp_path / "results.csv").read_text().startswith("setting,metric,")
    assert results["bank_dtype"] == "float32"  # test's default: the same tables on every machine
    # every table says how it was made: the evaluation options, as the module used them
    options = results["evaluation"]
    assert set(options) == set(NopeModule.EVALUATION_HPARAMS)
    assert options["test_template_level"] == 0 and options["two_way"] == 40 and options["bank_dtype"] == "float32"
    assert options["test_settings"] == ["benchmark", "reference_frame"] and options["elevation_head"] is None
    assert "Evaluated with: val_template_level" in md and "two_way 40" in md  # test's default ranking


@pytest.mark.parametrize("native, expected", [(True, "bfloat16"), (False, "float32")])
def test_bank_dtype_auto_follows_the_cpu(fake_dataset, tmp_path, monkeypatch, native, expected):
    """``bank_dtype: auto`` is bfloat16 only on a CPU that computes it natively (without it,
    bfloat16 is about 2x SLOWER than float32); chosen at the first bank and recorded."""
    import nope_pl.runtime

    monkeypatch.setattr(nope_pl.runtime, "native_bf16_cpu", lambda: native)
    ae = write_tiny_autoencoder(tmp_path / "ae")
    model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0,
                       test_settings=["benchmark"], bank_dtype="auto")
    dm = PairDataModule(root=str(fake_dataset), image_size=16, eval_batch_size=25, serve_images=False)
    trainer = pl.Trainer(logger=False, enable_progress_bar=False, default_root_dir=tmp_path,
                         callbacks=[ResultsWriter()], enable_model_summary=False, limit_test_batches=1)
    trainer.test(model, dm)
    assert json.loads((tmp_path / "results.json").read_text())["bank_dtype"] == expected
    with pytest.raises(ValueError, match="bank_dtype 'bf16'"):
        NopeModule(unet=tiny_unet_config(), encoder=str(ae), bank_dtype="bf16")


def test_reference_polar_angle_of_look_at_cameras():
    polar = torch.tensor([10.0, 45.0, 89.0])
    C = camera_position_from_spherical(torch.tensor([0.3, 2.0, 4.0]), torch.deg2rad(polar), 2.0)
    R = look_at(C)[:, :3, :3]
    torch.testing.assert_close(camera_polar_deg(R), polar, atol=1e-3, rtol=0)


def _test_with_mirror_head(model, fake_dataset, tmp_path, seed):
    """Save a random mirror-read elevation head at ``tmp_path / "head"`` for ``model``'s
    encoder, run ``test`` on the fake dataset (which attaches the flipped views' latents), and
    return the DataModule."""
    from nope_pl.models.elevation import ElevationConfig, ElevationHead, save_head

    torch.manual_seed(seed)
    head = ElevationHead(ElevationConfig(latent_channels=model.encoder.latent_channels,
                                         mirror_average=True))
    save_head(head, tmp_path / "head", model.encoder.fingerprint, {})
    dm = PairDataModule(root=str(fake_dataset), image_size=16, batch_size=16, eval_batch_size=25,
                        serve_images=False)
    trainer = pl.Trainer(logger=False, enable_progress_bar=False, default_root_dir=tmp_path,
                         callbacks=[ResultsWriter()], enable_model_summary=False)
    trainer.test(model, dm)
    return dm


def test_nothing_known_reads_a_mirror_head_with_the_flipped_references(fake_dataset, tmp_path):
    """An elevation head read with the mirror average (ElevationConfig.mirror_average): ``test``
    attaches the latents of every view flipped left-right, and the reference elevation used by
    ``reference_frame_estimated`` is the head's distribution averaged over the reference and
    its flip, computed here by hand from freshly encoded images."""
    from nope_pl.data.dataset import load_rgba, rgba_to_tensors, view_image_path

    ae = write_tiny_autoencoder(tmp_path / "ae")
    model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0,
                       test_settings=["reference_frame_estimated"], elevation_head=str(tmp_path / "head"))
    dm = _test_with_mirror_head(model, fake_dataset, tmp_path, seed=3)
    assert set(dm.mirror_latents) == set(dm.latents)
    assert json.loads((tmp_path / "results.json").read_text())["settings"]["reference_frame_estimated"]

    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(0, 50, 5)])
    split = dm.splits["unseen"]
    images = torch.stack([
        rgba_to_tensors(load_rgba(view_image_path(split.root, split.records[int(o)].idx, int(v)), 16))[0]
        for o, v in zip(batch.object_idx, batch.view_idx[:, 0], strict=True)])
    with torch.no_grad():
        flipped = model.encoder.encode(images.flip(-1))
        torch.testing.assert_close(batch.ref_latent_mirror, flipped, atol=1e-5, rtol=1e-4)
        loaded = model.elevation_head
        prob = (torch.softmax(loaded(model.encoder.encode(images)), -1) + torch.softmax(loaded(flipped), -1)) / 2
        expected = 90.0 - (prob * loaded.centres_deg).sum(-1)
        polar = model.estimate_elevation(batch.ref_latent, model.flipped_latent(batch)).polar_deg
    torch.testing.assert_close(polar, expected, atol=1e-4, rtol=1e-4)
    # the served images stand in for the cached flipped latents; without either, a clear error
    batch.ref_image, batch.ref_latent_mirror = images, None
    torch.testing.assert_close(model.flipped_latent(batch), flipped, atol=1e-5, rtol=1e-4)
    batch.ref_image = None
    with pytest.raises(ValueError, match="read with the mirror average"):
        model.flipped_latent(batch)


def test_query_elevation_prior_weighs_templates_by_the_query_camera_elevation(fake_dataset, tmp_path):
    """``query_elevation_prior``: the head reads the QUERY too (mirror-read: its flipped latent,
    served with the test data) and each template's log probability gains the log density of
    its direction's elevation (the query camera's, in the frame the reference elevation set up)
    under that estimate; computed here by hand from the distances and a normal's log pdf, for a
    setting on the estimated elevation and for ``benchmark`` (the object frame's +z up). The
    full sphere of ``reference_frame`` (no up known) is not touched; without a head the option
    is refused."""
    from nope_pl.retrieval.matching import resolve_temperature, squared_l2_distances

    ae = write_tiny_autoencoder(tmp_path / "ae")
    kwargs = dict(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0, two_way=0)  # forward, by hand
    with pytest.raises(ValueError, match="query_elevation_prior needs elevation_head"):
        NopeModule(**kwargs, query_elevation_prior=True)
    model = NopeModule(**kwargs, test_settings=["benchmark", "reference_frame_estimated", "reference_frame"],
                       elevation_head=str(tmp_path / "head"), query_elevation_prior=True,
                       query_elevation_std_scale=2.0)
    dm = _test_with_mirror_head(model, fake_dataset, tmp_path, seed=4)  # the queries' flips too
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(0, 50, 5)])
    assert batch.query_latent_mirror is not None
    model.eval()
    est = model.estimate_elevation(batch.query_latent, batch.query_latent_mirror)
    normal = torch.distributions.Normal(est.elevation_deg[:, None], 2.0 * est.std_deg[:, None])
    for setting in ("reference_frame_estimated", "benchmark"):
        with torch.no_grad():
            pred = model.predict_topk(batch, 3, setting)
            templates = model.templates(batch, setting, 0, batch.ref_latent)
            N = templates.num_templates
            predicted = torch.stack([
                model.unet(batch.ref_latent[i:i + 1].expand(N, -1, -1, -1), templates.R_templates[i])
                for i in range(len(batch))])  # (B, N, c, h, w)
            d = squared_l2_distances(batch.query_latent, predicted, "mean")  # (B, N)
            T = resolve_temperature(d, "auto")
            elevation = torch.rad2deg(torch.asin(templates.directions[:, 2].clamp(-1, 1)))
            expected = torch.log_softmax(-d / T[:, None] + normal.log_prob(elevation[None]), -1)
            model.query_elevation_prior = False
            unweighted = model.predict_topk(batch, 3, setting)
            model.query_elevation_prior = True
        best = expected.topk(3, -1)
        torch.testing.assert_close(pred.scores, best.values, atol=1e-4, rtol=1e-4)
        torch.testing.assert_close(pred.R_topk, templates.R_templates[torch.arange(len(batch))[:, None], best.indices])
        assert not torch.allclose(pred.scores, unweighted.scores), setting  # the prior did something
    with torch.no_grad():
        sphere = model.predict_topk(batch, 3, "reference_frame")
        model.query_elevation_prior = False
        again = model.predict_topk(batch, 3, "reference_frame")
    torch.testing.assert_close(sphere.scores, again.scores)  # and nothing on the full sphere


def test_validation_ranks_without_the_query_elevation(fake_dataset, tmp_path):
    """``query_elevation_prior`` is an evaluation option: ``fit``'s and ``validate``'s benchmark
    validation ignores it (the curves of every run stay comparable; the flipped views a
    mirror-read head needs are not even loaded there), while ``test``'s benchmark uses it."""
    ae = write_tiny_autoencoder(tmp_path / "ae")
    kwargs = dict(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0,
                  test_settings=["benchmark"], elevation_head=str(tmp_path / "head"))
    weighed = NopeModule(**kwargs, query_elevation_prior=True)
    dm = _test_with_mirror_head(weighed, fake_dataset, tmp_path, seed=4)
    plain = NopeModule(**kwargs)
    plain.load_state_dict(weighed.state_dict())
    trainer = pl.Trainer(logger=False, enable_progress_bar=False, default_root_dir=tmp_path,
                         enable_model_summary=False)
    assert trainer.validate(weighed, dm) == trainer.validate(plain, dm)
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(0, 50, 5)])
    with torch.no_grad():  # outside validation the same module weighs the benchmark's templates
        assert not torch.allclose(weighed.eval().predict_topk(batch, 3, "benchmark").scores,
                                  plain.eval().predict_topk(batch, 3, "benchmark").scores)


def test_two_way_rescores_the_forward_candidates_by_the_reference_predicted_back(setup):
    """``two_way=K``: each pair's forward top-K templates re-ranked by the summed forward and
    backward distances (the reference predicted from the query and ``R.T``), written out here
    with the U-Net itself; the other settings' machinery is shared, so benchmark suffices."""
    from nope_pl.retrieval.matching import squared_l2_distances

    dm, model, _ = setup
    dm.setup("test")
    dm.attach_latents(model.encoder)
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(0, 50, 5)])
    model.eval()
    with torch.no_grad():
        model.two_way, model.mirror_pair = 0, False
        forward = model.predict_topk(batch, 6, "benchmark")
        model.two_way = 6
        both = model.predict_topk(batch, 3, "benchmark")
        B = len(batch)
        R = forward.R_topk  # (B, 6, 3, 3), forward order
        d_fwd = torch.stack([squared_l2_distances(batch.query_latent[i:i + 1],
                                                  model.unet(batch.ref_latent[i:i + 1].expand(6, -1, -1, -1), R[i])[None])[0]
                             for i in range(B)])
        d_back = torch.stack([squared_l2_distances(batch.ref_latent[i:i + 1],
                                                   model.unet(batch.query_latent[i:i + 1].expand(6, -1, -1, -1),
                                                              R[i].transpose(-1, -2))[None])[0]
                              for i in range(B)])
    order = (d_fwd + d_back).argsort(dim=1, stable=True)[:, :3]
    torch.testing.assert_close(both.R_topk, R[torch.arange(B)[:, None], order], rtol=0, atol=0)
    assert (both.scores[:, :-1] >= both.scores[:, 1:]).all()  # ranked by the two-way score
    with pytest.raises(ValueError, match="two_way"):
        NopeModule(unet=tiny_unet_config(), encoder="embedded", two_way=-1)


def test_mirror_pair_adds_the_flipped_pairs_two_readings(setup):
    """``mirror_pair``: the two-way candidates also scored on both images flipped left-right
    (:func:`~nope_pl.retrieval.two_way.mirrored_distances` of the flipped latents, cached by
    ``attach_latents(mirrored=True)``); a query whose latent was dropped (a sweep degrading it)
    has its flipped latent encoded from its image, not read from the cache of the clean view."""
    import dataclasses

    from nope_pl.retrieval.matching import squared_l2_distances
    from nope_pl.retrieval.two_way import (
        DEFAULT_MIRROR_PAIR,
        backward_distances,
        mirrored_distances,
    )

    dm, model, _ = setup
    assert model.mirror_pair == DEFAULT_MIRROR_PAIR and model.reads_mirror("test") and not model.reads_mirror("fit")
    dm.setup("test")
    dm.attach_latents(model.encoder, mirrored=True)
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(0, 50, 5)])
    model.eval()
    with torch.no_grad():
        model.two_way, model.mirror_pair = 0, False
        forward = model.predict_topk(batch, 6, "benchmark")
        model.two_way, model.mirror_pair = 6, True
        four = model.predict_topk(batch, 3, "benchmark")
        R = forward.R_topk  # (B, 6, 3, 3), forward order
        d_fwd = torch.stack([squared_l2_distances(batch.query_latent[i:i + 1],
                                                  model.unet(batch.ref_latent[i:i + 1].expand(6, -1, -1, -1), R[i])[None])[0]
                             for i in range(len(batch))])
        total = (d_fwd + backward_distances(model.unet, batch.ref_latent, batch.query_latent, R)
                 + mirrored_distances(model.unet, batch.ref_latent_mirror, batch.query_latent_mirror, R))
        order = total.argsort(dim=1, stable=True)[:, :3]
        torch.testing.assert_close(four.R_topk, R[torch.arange(len(batch))[:, None], order], rtol=0, atol=0)
        # a degraded query: its latent dropped, the cached flipped one is of the clean view
        image = torch.rand(len(batch), 3, 16, 16, generator=torch.Generator().manual_seed(0))
        dark = dataclasses.replace(batch, query_image=image, query_latent=None)
        assert dark.query_latent_mirror is not None  # the clean view's, not to be read
        torch.testing.assert_close(model.mirrored_latent(dark, "query"), model.encoder.encode(image.flip(-1)))
        assert torch.equal(model.mirrored_latent(batch, "query"), batch.query_latent_mirror)
        dropped = dataclasses.replace(batch, query_latent=None, query_image=None)
        with pytest.raises(ValueError, match="flipped"):
            model.mirrored_latent(dropped, "query")


def test_two_way_ranks_test_and_predict_while_validation_stays_forward(setup):
    """The default (two-way top-40) is ``test``'s and ``predict``'s ranking; validation, in
    ``fit`` (its sanity check included) and ``validate``, ranks forward, so the curves of runs
    trained before and after the switch compare."""
    from types import SimpleNamespace

    from nope_pl.retrieval.two_way import DEFAULT_TWO_WAY

    dm, model, _ = setup
    dm.setup("test")
    dm.attach_latents(model.encoder, mirrored=model.reads_mirror("test"))  # as NopeModule.setup does
    batch = collate_pairs([dm.eval_dataset("unseen")[i] for i in range(0, 50, 5)])
    model.eval()
    assert model.two_way == DEFAULT_TWO_WAY and model.ranking_two_way() == DEFAULT_TWO_WAY  # no trainer
    with torch.no_grad():
        model._trainer = SimpleNamespace(validating=False, sanity_checking=False)  # test / predict
        both = model.predict_topk(batch, 3, "benchmark")
        for stage in ({"validating": True, "sanity_checking": False}, {"validating": False, "sanity_checking": True}):
            model._trainer = SimpleNamespace(**stage)
            assert model.ranking_two_way() == 0
            in_validation = model.predict_topk(batch, 3, "benchmark")
        model._trainer, model.two_way = None, 0
        forward = model.predict_topk(batch, 3, "benchmark")
    torch.testing.assert_close(in_validation.scores, forward.scores, rtol=0, atol=0)
    assert not torch.equal(both.scores, forward.scores)  # the two-way scores are another ranking


def test_checkpoint_monitor_follows_the_novel_instances_never_the_unseen(fake_dataset, tmp_path):
    """`val/acc30`, what `best.ckpt` is chosen by, is the novel instances' top-1 Acc30 (a
    development split: new objects of the training categories). The unseen categories are
    test data: they are validated and reported, never the monitor. A monitor split the data
    does not evaluate is refused by name before any step."""
    ae = write_tiny_autoencoder(tmp_path / "ae")

    def fit(**kwargs):
        dm = PairDataModule(root=str(fake_dataset), image_size=16, batch_size=16, eval_batch_size=25,
                            serve_images=False)
        model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), warmup_steps=1,
                           test_template_level=0, test_settings=["benchmark"], **kwargs)
        trainer = pl.Trainer(max_steps=2, logger=False, enable_progress_bar=False,
                             default_root_dir=tmp_path, val_check_interval=2,
                             check_val_every_n_epoch=None, num_sanity_val_steps=0,
                             enable_model_summary=False, enable_checkpointing=False)
        trainer.fit(model, dm)
        return model, trainer.callback_metrics

    model, logged = fit()
    assert model.monitor_split == "novel_instances"
    # both monitored figures come from the novel instances (the median tells the splits apart
    # on this tiny data, where both accuracies can be equal)
    novel, unseen = "val/novel_instances/mean/top1/", "val/unseen/mean/top1/"
    assert float(logged["val/acc30"]) == float(logged[novel + "acc30"])
    assert float(logged["val/median"]) == float(logged[novel + "median"])
    assert float(logged[unseen + "median"]) != float(logged[novel + "median"])  # reported beside it
    with pytest.raises(ValueError, match=r"monitor_split 'held_out' is not an evaluation split"):
        fit(monitor_split="held_out")

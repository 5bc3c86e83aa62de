"""``nope_pl.sweeps.readings``: many readings of one NOPE model in one pass give, reading by
reading, what a model built with those options gives alone, beside the no-image baselines."""

import pytest
import torch
from fake_data import tiny_unet_config, write_tiny_autoencoder

from nope_pl.data.datamodule import PairDataModule
from nope_pl.lit.base import PosePrediction
from nope_pl.lit.nope import NopeModule
from nope_pl.lit.prior import PriorBaselineModule
from nope_pl.metrics import PoseErrorMetric
from nope_pl.models.elevation import ElevationConfig, ElevationHead, save_head
from nope_pl.sweeps.readings import Reading, evaluate_readings


def test_reading_names_and_bad_readings():
    assert Reading("reference_frame_hint").name == "hint"
    assert Reading("reference_frame_marginal", 1.0).name == "marginal+query"
    assert Reading("reference_frame_estimated", 1.93).name == "estimated+query x1.93"
    assert Reading("benchmark", 1.0).name == "benchmark+query"
    with pytest.raises(ValueError, match="reading setting 'reference_frame'"):
        Reading("reference_frame")  # the full sphere has no up for the query's elevation
    with pytest.raises(ValueError, match="positive"):
        Reading("reference_frame_hint", 0.0)


def _model(ae, head, **options):
    return NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0,
                      elevation_head=str(head), **options)


def test_each_reading_matches_a_model_built_with_its_options(fake_dataset, tmp_path):
    ae = write_tiny_autoencoder(tmp_path / "ae", seed=0)  # the same models whatever ran before
    torch.manual_seed(5)
    model = _model(ae, tmp_path / "head")
    save_head(ElevationHead(ElevationConfig(latent_channels=model.encoder.latent_channels,
                                            mirror_average=True)),
              tmp_path / "head", model.encoder.fingerprint, {})
    state = model.state_dict()
    dm = PairDataModule(root=str(fake_dataset), image_size=16, eval_batch_size=25,
                        serve_images=True, eval_splits=["unseen"])
    dm.setup("test")
    dm.attach_latents(model.encoder)  # the mirror-read head's flipped views: encoded from pixels
    categories = dm.split_categories("unseen")
    lookup = torch.tensor([categories.index(c) if c in categories else -1 for c in dm.category_names])
    loader = dm.test_dataloader()[0]  # the reference loops below read the pairs as Lightning does
    readings = [Reading("benchmark"), Reading("benchmark", 1.0),
                Reading("reference_frame_hint"), Reading("reference_frame_hint", 2.0),
                Reading("reference_frame_marginal"), Reading("reference_frame_marginal", 1.0)]
    identity = PriorBaselineModule("identity")
    got = evaluate_readings(model, dm, "unseen", readings, {"identity": identity},
                            topk=(1, 3))
    assert set(got) == {"benchmark", "benchmark+query", "hint", "hint+query x2", "marginal",
                        "marginal+query", "identity"}
    assert model.query_elevation_prior is False and model.query_elevation_std_scale == 1.0  # restored

    for reading in readings:  # the reference: a fresh model with the reading's options, alone
        options = {} if reading.query_std_scale is None else {
            "query_elevation_prior": True, "query_elevation_std_scale": reading.query_std_scale}
        alone = _model(ae, tmp_path / "head", **options).eval()
        alone.load_state_dict(state)
        metric = PoseErrorMetric(categories, topk=(1, 3), thresholds_deg=(15.0, 30.0))
        with torch.no_grad():
            for batch in loader:
                errors = alone.errors_deg(batch, alone.predict_topk(batch, 3, reading.setting))
                metric.update(errors, lookup[batch.category_idx])
        assert got[reading.name].to_flat_dict() == metric.compute().to_flat_dict(), reading.name
    # the query's elevation changes the answers (else the comparison above shows nothing)
    assert got["hint"].to_flat_dict() != got["hint+query x2"].to_flat_dict()

    metric = PoseErrorMetric(categories, topk=(1, 3), thresholds_deg=(15.0, 30.0))
    for batch in loader:
        eye = torch.eye(3).expand(len(batch), 3, 3, 3)
        metric.update(identity.errors_deg(batch, PosePrediction(eye, torch.zeros(len(batch), 3))),
                      lookup[batch.category_idx])
    assert got["identity"].to_flat_dict() == metric.compute().to_flat_dict()


def test_readings_need_distinct_names_and_a_head(fake_dataset, tmp_path):
    ae = write_tiny_autoencoder(tmp_path / "ae")
    model = NopeModule(unet=tiny_unet_config(), encoder=str(ae), test_template_level=0)
    with pytest.raises(ValueError, match="no elevation_head"):
        evaluate_readings(model, None, "unseen", [Reading("reference_frame_hint")])
    with pytest.raises(ValueError, match="each must be different"):
        evaluate_readings(model, None, "unseen",
                          [Reading("reference_frame_hint"), Reading("reference_frame_hint")])

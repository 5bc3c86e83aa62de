"""The reference-elevation head: its distribution, its files, the shipped head's accuracy on
objects it never saw, and its use by `pose` when nothing is known of the reference."""

from __future__ import annotations

import json

import pytest
import torch

from nope_pl.errors import CheckpointError
from nope_pl.inference.nope import NOTHING_KNOWN_SETTING
from nope_pl.models.elevation import (
    ElevationConfig,
    ElevationEnsemble,
    ElevationHead,
    load_head,
    resolve_head_path,
    save_head,
)


def test_estimate_is_the_mean_and_spread_of_the_bin_distribution():
    head = ElevationHead(ElevationConfig(bins=18))
    assert head.centres_deg[0] == 2.5 and head.centres_deg[-1] == 87.5
    with torch.no_grad():  # a head that always puts all its mass on the bin 40-45 degrees
        for p in head.parameters():
            p.zero_()
        head.classifier.bias[8] = 50.0
    est = head.estimate(torch.zeros(2, 4, 16, 16))
    torch.testing.assert_close(est.elevation_deg, torch.full((2,), 42.5))
    assert float(est.std_deg.max()) < 1e-3 and torch.allclose(est.polar_deg, torch.full((2,), 47.5))
    targets = head.soft_targets(torch.tensor([42.5, 0.0]))
    assert targets.argmax(-1).tolist() == [8, 0] and torch.allclose(targets.sum(-1), torch.ones(2))


def test_a_mirror_head_averages_the_view_and_its_flip_and_needs_the_flip(tmp_path):
    torch.manual_seed(0)
    head = ElevationHead(ElevationConfig(mirror_average=True))
    view, flipped = torch.randn(3, 4, 16, 16), torch.randn(3, 4, 16, 16)
    est = head.estimate(view, flipped)
    with torch.no_grad():
        prob = (torch.softmax(head(view), -1) + torch.softmax(head(flipped), -1)) / 2
    torch.testing.assert_close(est.prob, prob)
    torch.testing.assert_close(est.elevation_deg, (prob * head.centres_deg).sum(-1))
    with pytest.raises(ValueError, match="read with the mirror average"):
        head.estimate(view)
    with pytest.raises(ValueError, match="expected the shape of latent"):
        head.estimate(view, flipped[:2])
    # how the head is read travels with its files; a head written before the option reads one view
    save_head(head, tmp_path / "m", "enc", {})
    assert load_head(tmp_path / "m")[0].config.mirror_average is True
    save_head(ElevationHead(), tmp_path / "old", "enc", {})
    meta = json.loads((tmp_path / "old.json").read_text())
    del meta["config"]["mirror_average"]
    (tmp_path / "old.json").write_text(json.dumps(meta))
    old = load_head(tmp_path / "old")[0]
    assert old.config.mirror_average is False
    torch.testing.assert_close(old.estimate(view).prob, old.probabilities(view))


def test_an_ensemble_reads_the_mean_of_its_members_distributions(tmp_path):
    torch.manual_seed(0)
    members = [ElevationHead(ElevationConfig(mirror_average=True)) for _ in range(3)]
    ensemble = ElevationEnsemble(members)
    view, flipped = torch.randn(4, 4, 16, 16), torch.randn(4, 4, 16, 16)
    with torch.no_grad():  # each member read as trained (view and flip), then the three averaged
        prob = sum((torch.softmax(m(view), -1) + torch.softmax(m(flipped), -1)) / 2 for m in members) / 3
    est = ensemble.estimate(view, flipped)
    torch.testing.assert_close(est.prob, prob)
    torch.testing.assert_close(est.elevation_deg, (prob * members[0].centres_deg).sum(-1))
    with pytest.raises(ValueError, match="read with the mirror average"):
        ensemble.estimate(view)
    # disagreeing members: the ensemble's spread covers both, wider than either's
    a, b = ElevationHead(), ElevationHead()
    with torch.no_grad():
        for p in [*a.parameters(), *b.parameters()]:
            p.zero_()
        a.classifier.bias[2], b.classifier.bias[12] = 50.0, 50.0  # 12.5 and 62.5 degrees
    both = ElevationEnsemble([a, b]).estimate(torch.zeros(1, 4, 16, 16))
    assert float(both.elevation_deg) == pytest.approx(37.5) and float(both.std_deg) == pytest.approx(25.0)
    # one file like a single head, loaded back as an ensemble
    save_head(ensemble, tmp_path / "ens", "enc", {"members_from": ["x", "y", "z"]})
    loaded, meta = load_head(tmp_path / "ens", "enc")
    assert isinstance(loaded, ElevationEnsemble) and len(meta["members"]) == 3
    torch.testing.assert_close(loaded.estimate(view, flipped).elevation_deg, est.elevation_deg,
                               atol=0.05, rtol=0)
    with pytest.raises(ValueError, match="member 1: bins 9"):
        ElevationEnsemble([ElevationHead(), ElevationHead(ElevationConfig(bins=9))])
    with pytest.raises(ValueError, match="at least one member"):
        ElevationEnsemble([])
    # weights that do not fit the architecture the JSON describes: a clear error naming the file
    meta["members"] = meta["members"][:2]
    (tmp_path / "ens.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="ens.safetensors: its weights do not fit"):
        load_head(tmp_path / "ens")


def test_files_round_trip_in_float16_and_check_the_encoder(tmp_path):
    head = ElevationHead()
    path = save_head(head, tmp_path / "head", "enc-1", {"trained_on": "test"})
    assert path.stat().st_size < 1_000_000  # float16, about 0.5 MB
    loaded, meta = load_head(tmp_path / "head", "enc-1")
    assert meta["trained_on"] == "test"
    x = torch.randn(3, 4, 16, 16)
    torch.testing.assert_close(loaded(x), head.half().float()(x), atol=1e-2, rtol=1e-2)
    with pytest.raises(CheckpointError, match="trained on encoder 'enc-1'"):
        load_head(tmp_path / "head", "enc-2")
    with pytest.raises(CheckpointError, match="expected head.safetensors"):
        load_head(tmp_path / "missing" / "head")


def test_the_shipped_head_is_for_the_embedded_encoder():
    meta = json.loads(resolve_head_path("protocol").with_suffix(".json").read_text())
    from nope_pl.models.encoder import FrozenEncoder

    assert meta["encoder_fingerprint"] == FrozenEncoder("embedded").fingerprint
    assert meta["trained_on"]["split"] == "train"  # the 13 training categories only


@pytest.mark.slow
@pytest.mark.parametrize(("name", "bound"), [("protocol", 20.0), ("general", 10.0)])
def test_shipped_head_error_on_unseen_objects_is_bounded(tmp_path, name, bound):
    """Fresh renders (a dataset seed no shipped model was trained with) of the unseen
    categories: the mean absolute elevation error stays under a pinned bound (validation:
    `protocol` 13.8 deg on categories it never saw; `general`, which trained on other
    instances of these categories, 6.7 deg)."""
    from nope_pl.render import egl_available, render_dataset

    ok, why = egl_available()
    if not ok:
        pytest.skip(f"EGL unavailable: {why[:200]}")
    from nope_pl.data.dataset import load_rgba, read_split, rgba_to_tensors, view_image_path
    from nope_pl.lit.elevation import elevation_deg
    from nope_pl.models.encoder import FrozenEncoder

    root = render_dataset(tmp_path / "ds", {"unseen": 2}, image_size=64, seed=4242, workers=0,
                          progress=False)
    split = read_split(root, "unseen")
    images = torch.stack([rgba_to_tensors(load_rgba(view_image_path(split.root, r.idx, v)))[0]
                          for r in split.records for v in range(10)])
    truth = elevation_deg(split.T_cam_obj[:, :, :3, :3].reshape(-1, 3, 3).float())
    head, _ = load_head(name)
    encoder = FrozenEncoder("embedded")
    mirror = encoder.encode(images.flip(-1)) if head.config.mirror_average else None  # as it is read
    est = head.estimate(encoder.encode(images), mirror)
    mae = float((est.elevation_deg - truth).abs().mean())
    assert mae < bound, mae
    assert float(est.std_deg.mean()) > 1.0  # an uncertainty, not a point mass


def test_pose_estimates_the_elevation_when_nothing_is_known(tiny_ckpt, tiny_dataset, tmp_path):
    from nope_pl.inference import read_checkpoint
    from nope_pl.inference.cli import main

    encoder = read_checkpoint(tiny_ckpt).build().encoder
    save_head(ElevationHead(ElevationConfig(latent_channels=encoder.latent_channels)),
              tmp_path / "head", encoder.fingerprint, {})
    view = str(tiny_dataset / "unseen" / "images" / "000000" / "000000_ref.png")
    out = tmp_path / "out"
    argv = ["--ckpt", str(tiny_ckpt), "--ref", view, "--query", view, "--level", "0",
            "--no-figure", "--elevation-head", str(tmp_path / "head"), "--out", str(out)]
    assert main(argv) == 0
    pose = json.loads((out / "pose.json").read_text())
    assert pose["template_setting"] == NOTHING_KNOWN_SETTING and pose["num_templates"] == 25
    e = pose["ref_elevation"]
    assert e["source"] == "estimated" and 0 <= e["elevation_deg"] <= 90 and e["std_deg"] > 0
    assert e["read"] == "view"  # a head without the mirror average reads the reference alone
    # a given elevation wins, and `--elevation-head none` keeps the full sphere
    assert main([*argv, "--ref-elevation-deg", "30", "--out", str(tmp_path / "o2")]) == 0
    given = json.loads((tmp_path / "o2" / "pose.json").read_text())
    assert given["template_setting"] == "reference_frame_hint"
    assert given["ref_elevation"] == {"source": "given", "elevation_deg": 30.0}
    assert main([*argv[:-4], "--elevation-head", "none", "--out", str(tmp_path / "o3")]) == 0
    none = json.loads((tmp_path / "o3" / "pose.json").read_text())
    assert none["template_setting"] == "reference_frame" and none["num_templates"] == 42


def test_pose_reads_a_mirror_head_with_the_reference_flipped(tiny_ckpt, tiny_dataset, tmp_path):
    from nope_pl.inference import NopePoseEstimator, read_checkpoint

    encoder = read_checkpoint(tiny_ckpt).build().encoder
    torch.manual_seed(1)
    head = ElevationHead(ElevationConfig(latent_channels=encoder.latent_channels, mirror_average=True))
    save_head(head, tmp_path / "head", encoder.fingerprint, {})
    est = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, elevation_head=str(tmp_path / "head"))
    ref = est.load(tiny_dataset / "unseen" / "images" / "000000" / "000000_ref.png")
    bank = est.reference_bank(ref)
    loaded = est.elevation_head
    with torch.no_grad():
        prob = (loaded.probabilities(est.encode(ref.image)) + loaded.probabilities(est.encode(ref.image.flip(-1)))) / 2
    assert bank.ref_elevation["read"] == "view_and_mirror"
    assert bank.ref_elevation["elevation_deg"] == pytest.approx(float((prob * loaded.centres_deg).sum()), abs=0.01)


def test_pose_weighs_templates_by_the_query_elevation_with_nothing_known(tiny_ckpt, tiny_dataset, tmp_path):
    """``query_elevation``: ``auto`` weighs the templates by the query's estimated elevation
    (read with the mirror average, like the reference) when the reference elevation was
    estimated or given, not with a known pose; ``off`` never. The distribution is the plain
    one times the normal density of each template direction's elevation, renormalised."""
    from nope_pl.inference import NopePoseEstimator, read_checkpoint
    from nope_pl.inference.images import InputError

    encoder = read_checkpoint(tiny_ckpt).build().encoder
    torch.manual_seed(2)
    head = ElevationHead(ElevationConfig(latent_channels=encoder.latent_channels, mirror_average=True))
    save_head(head, tmp_path / "head", encoder.fingerprint, {})
    images = tiny_dataset / "unseen" / "images" / "000000"
    kw = dict(level=0, elevation_head=str(tmp_path / "head"))
    est = {q: NopePoseEstimator.from_checkpoint(tiny_ckpt, query_elevation=q, **kw) for q in ("auto", "off")}
    ref, query = est["auto"].load(images / "000000_ref.png"), est["auto"].load(images / "000003_query.png")
    bank = est["auto"].reference_bank(ref)
    weighed, plain = est["auto"].match(bank, query), est["off"].match(bank, query)
    assert plain.query_elevation is None
    assert weighed.query_elevation["read"] == "view_and_mirror"
    loaded = est["auto"].elevation_head
    with torch.no_grad():
        prob = (loaded.probabilities(est["auto"].encode(query.image))
                + loaded.probabilities(est["auto"].encode(query.image.flip(-1)))) / 2
    mean = float((prob * loaded.centres_deg).sum())
    std = float(((prob * (loaded.centres_deg - mean) ** 2).sum()).sqrt())
    assert weighed.query_elevation["elevation_deg"] == pytest.approx(mean, abs=0.01)
    elevation = torch.rad2deg(torch.asin(bank.directions[:, 2].clamp(-1, 1)))
    expected = plain.prob * torch.distributions.Normal(mean, std).log_prob(elevation).exp()
    torch.testing.assert_close(weighed.prob, expected / expected.sum(), atol=1e-4, rtol=1e-3)
    given = est["auto"].reference_bank(ref, ref_polar_deg=60.0)
    assert est["auto"].match(given, query).query_elevation is not None
    assert est["off"].match(given, query).query_elevation is None
    from nope_pl.geometry import camera_position_from_spherical, look_at

    R_ref = look_at(camera_position_from_spherical(torch.tensor(0.5), torch.tensor(1.0), 1.0))[:3, :3]
    known = est["auto"].reference_bank(ref, R_ref=R_ref)  # benchmark templates: not touched
    assert est["auto"].match(known, query).query_elevation is None
    with pytest.raises(InputError, match="--query-elevation 'sometimes'"):
        NopePoseEstimator.from_checkpoint(tiny_ckpt, query_elevation="sometimes", **kw)


def test_log_density_is_a_normal_log_pdf_up_to_a_constant_per_image():
    """ElevationEstimate.log_density against torch.distributions.Normal (an independent
    reference): equal up to one constant per image, for (N,) and (B, N) elevations; the std
    scale widens it; bad shapes and scales are refused."""
    from nope_pl.models.elevation import ElevationEstimate

    est = ElevationEstimate(elevation_deg=torch.tensor([20.0, 55.0]), std_deg=torch.tensor([4.0, 9.0]),
                            prob=torch.full((2, 18), 1 / 18))
    grid = torch.tensor([0.0, 10.0, 30.0, 60.0, 90.0])
    for scale in (1.0, 2.5):
        ours = est.log_density(grid, scale)
        ref = torch.distributions.Normal(est.elevation_deg[:, None], scale * est.std_deg[:, None]).log_prob(grid)
        diff = ours - ref
        torch.testing.assert_close(diff, diff[:, :1].expand_as(diff))
    per_image = torch.stack([grid, grid + 5])
    torch.testing.assert_close(est.log_density(per_image)[1], est.log_density(grid + 5)[1])
    with pytest.raises(ValueError, match="for 2 estimates"):
        est.log_density(torch.zeros(3, 5))
    with pytest.raises(ValueError, match="std_scale"):
        est.log_density(grid, 0.0)


def test_pose_takes_an_ensemble_file_as_its_head(tiny_ckpt, tiny_dataset, tmp_path):
    from nope_pl.inference import NopePoseEstimator, read_checkpoint

    encoder = read_checkpoint(tiny_ckpt).build().encoder
    torch.manual_seed(2)
    members = [ElevationHead(ElevationConfig(latent_channels=encoder.latent_channels, mirror_average=True))
               for _ in range(2)]
    save_head(ElevationEnsemble(members), tmp_path / "ens", encoder.fingerprint, {})
    est = NopePoseEstimator.from_checkpoint(tiny_ckpt, level=0, elevation_head=str(tmp_path / "ens"))
    assert isinstance(est.elevation_head, ElevationEnsemble)
    ref = est.load(tiny_dataset / "unseen" / "images" / "000000" / "000000_ref.png")
    bank = est.reference_bank(ref)
    view, flipped = est.encode(ref.image), est.encode(ref.image.flip(-1))
    expected = est.elevation_head.estimate(view, flipped)  # the loaded members, each view + flip
    assert bank.ref_elevation["read"] == "view_and_mirror"
    assert bank.ref_elevation["elevation_deg"] == pytest.approx(float(expected.elevation_deg[0]), abs=0.01)
    assert bank.ref_elevation["std_deg"] == pytest.approx(float(expected.std_deg[0]), abs=0.01)

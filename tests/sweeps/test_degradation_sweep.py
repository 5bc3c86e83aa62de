"""`python -m nope_pl sweep degradation`: every real-photo degradation runs end to end; each one
changes the query (and only the query); the camera roll moves the ground truth the way the
image moves, checked by projecting a point."""

import json

import kornia
import pytest
import torch

from nope_pl.cli import main
from nope_pl.data.datamodule import PairDataModule
from nope_pl.geometry import is_rotation
from nope_pl.sweeps.degradation import DEGRADATIONS, camera_roll


@pytest.fixture
def batch(fake_dataset):
    dm = PairDataModule(root=str(fake_dataset), image_size=16, eval_batch_size=25, serve_images=True)
    dm.setup("test")
    return next(iter(dm.test_dataloader()[0]))


@pytest.mark.parametrize("name", list(DEGRADATIONS))
def test_each_degradation_changes_the_query_only_and_is_deterministic(batch, name):
    fn = DEGRADATIONS[name][1]
    ids = torch.arange(len(batch))
    out, again = fn(batch, ids, 0), fn(batch, ids, 0)
    assert torch.equal(out.query_image, again.query_image)
    assert out.query_image.shape == batch.query_image.shape
    assert 0 <= out.query_image.min() and out.query_image.max() <= 1
    assert out.query_latent is None  # encoded again from the degraded pixels
    assert torch.equal(out.ref_image, batch.ref_image) and torch.equal(out.R_ref, batch.R_ref)
    changed = not torch.equal(out.query_image, batch.query_image)
    assert changed == (name != "clean"), name
    moved = not torch.equal(out.R_query_ref, batch.R_query_ref)
    assert moved == (name == "roll_8deg"), name
    assert torch.allclose(out.R_query_ref, out.R_query @ batch.R_ref.transpose(-1, -2), atol=1e-5)


def test_the_roll_ground_truth_follows_the_image():
    """A point projects to pixel u; rotating the image by +a (kornia, counter-clockwise on
    screen) moves a bright dot at u to where camera_roll(a) @ p projects."""
    f, c = 40.0, 31.5
    K = torch.tensor([[f, 0, c], [0, f, c], [0, 0, 1.0]])
    p = torch.tensor([0.25, -0.1, 1.0])  # right of and above the centre (y is down)
    u = K @ p
    u = u[:2] / u[2]
    image = torch.zeros(1, 1, 64, 64)
    image[0, 0, int(round(u[1].item())), int(round(u[0].item()))] = 1.0
    angle = 20.0
    rotated = kornia.geometry.transform.rotate(image, torch.tensor([angle]))
    rows, cols = torch.nonzero(rotated[0, 0] > 0.05, as_tuple=True)
    w = rotated[0, 0, rows, cols]
    seen = torch.stack([(cols * w).sum() / w.sum(), (rows * w).sum() / w.sum()])
    R = camera_roll(angle)
    assert is_rotation(R)
    q = K @ (R @ p)
    expected = q[:2] / q[2]
    assert torch.allclose(seen, expected, atol=0.75), (seen, expected)
    q_wrong = K @ (R.T @ p)
    assert not torch.allclose(seen, q_wrong[:2] / q_wrong[2], atol=3.0)


def test_sweep_degradation_end_to_end(tiny_ckpt, tiny_dataset, tmp_path):
    out = tmp_path / "deg"
    rc = main(["sweep", "degradation", "--ckpt", str(tiny_ckpt), "--name", "tiny",
               "--data-root", str(tiny_dataset), "--template-level", "0", "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "degradation.json").read_text())
    assert list(data["models"]["tiny"]) == list(DEGRADATIONS)
    assert all(0 <= v["acc30"] <= 100 for v in data["models"]["tiny"].values())
    assert (out / "degradation.png").stat().st_size > 0
    assert "mask_fringe" in (out / "degradation.md").read_text()
    assert data["evaluation"]["tiny"]["two_way"] == 40  # test's ranking, said in the file
    forward = tmp_path / "forward"
    assert main(["sweep", "degradation", "--ckpt", str(tiny_ckpt), "--name", "tiny", "--data-root",
                 str(tiny_dataset), "--template-level", "0", "--degradations", "jpeg_q20", "--two-way", "0",
                 "--out", str(forward)]) == 0
    assert json.loads((forward / "degradation.json").read_text())["evaluation"]["tiny"]["two_way"] == 0


@pytest.mark.parametrize("name", ["underexposed", "roll_8deg", "mask_fringe"])
def test_the_reference_side_degrades_the_reference_only(batch, name):
    """``side="reference"``: the same degradation lands on the reference; the query and its
    pose stay; a roll moves the reference camera and the relative rotation with it."""
    from nope_pl.geometry import relative_rotation
    from nope_pl.sweeps.degradation import _swap

    fn = DEGRADATIONS[name][1]
    ids = torch.arange(len(batch))
    back = _swap(_swap(batch))
    assert torch.equal(back.ref_image, batch.ref_image) and torch.equal(back.view_idx, batch.view_idx)
    torch.testing.assert_close(back.R_query_ref, batch.R_query_ref, atol=1e-5, rtol=0)
    out = _swap(fn(_swap(batch), ids, 0))
    assert torch.equal(out.query_image, batch.query_image) and torch.equal(out.R_query, batch.R_query)
    assert not torch.equal(out.ref_image, batch.ref_image) and out.ref_latent is None
    torch.testing.assert_close(out.R_query_ref, relative_rotation(out.R_query, out.R_ref), atol=1e-5, rtol=0)
    if name == "roll_8deg":
        torch.testing.assert_close(out.R_ref, camera_roll(8.0) @ batch.R_ref, atol=1e-6, rtol=0)


def test_sweep_reference_side_and_exposure_match_end_to_end(tiny_ckpt, tiny_dataset, tmp_path):
    out = tmp_path / "deg_ref"
    rc = main(["sweep", "degradation", "--ckpt", str(tiny_ckpt), "--name", "tiny", "--side", "reference",
               "--exposure-match", "--degradations", "clean", "underexposed", "roll_8deg",
               "--data-root", str(tiny_dataset), "--template-level", "0", "--out", str(out)])
    assert rc == 0
    data = json.loads((out / "degradation.json").read_text())
    assert data["side"] == "reference" and data["exposure_match"] is True
    assert list(data["models"]["tiny"]) == ["clean", "underexposed", "roll_8deg"]
    assert "Degraded references" in (out / "degradation.md").read_text()


def test_an_interrupted_sweep_resumes_after_its_last_finished_batch(tiny_ckpt, tiny_dataset, tmp_path,
                                                                    monkeypatch):
    """A sweep killed in its second batch keeps the first in OUT/partial/; the same command
    then computes the second batch only and writes the figures of an uninterrupted run."""
    from nope_pl.lit.nope import NopeModule

    args = ["sweep", "degradation", "--ckpt", str(tiny_ckpt), "--name", "tiny", "--data-root",
            str(tiny_dataset), "--template-level", "0", "--batch-size", "25",  # 2 batches of 25 pairs
            "--degradations", "clean", "jpeg_q20", "--two-way", "0"]
    whole = tmp_path / "whole"
    assert main(args + ["--out", str(whole)]) == 0
    assert not (whole / "partial").exists()  # cleared once the figures are written

    original, calls = NopeModule.predict_topk, []

    def predict(self, *a, **k):
        calls.append(1)
        if interrupt_after is not None and len(calls) > interrupt_after:
            raise KeyboardInterrupt
        return original(self, *a, **k)

    monkeypatch.setattr(NopeModule, "predict_topk", predict)
    out = tmp_path / "resumed"
    interrupt_after = 2  # two variants per batch: killed in the second batch
    assert main(args + ["--out", str(out)]) == 130  # the CLI's exit code for an interrupt
    assert len(list((out / "partial").glob("*.pt"))) == 1 and not (out / "degradation.json").exists()
    calls.clear()
    interrupt_after = None
    assert main(args + ["--out", str(out)]) == 0
    assert len(calls) == 2  # the second batch's two variants, nothing else recomputed
    assert json.loads((out / "degradation.json").read_text())["models"] == \
        json.loads((whole / "degradation.json").read_text())["models"]
    assert not (out / "partial").exists()

    # a changed sweep (another seed) does not reuse the progress of this one
    seeded = tmp_path / "seeded"
    interrupt_after = 2
    calls.clear()
    assert main(args + ["--out", str(seeded)]) == 130
    interrupt_after = None
    calls.clear()
    assert main(args + ["--seed", "1", "--out", str(seeded)]) == 0
    assert len(calls) == 4  # both batches computed afresh
    # the seed-0 sweep's progress is another sweep's: kept, for its own re-run
    assert len(list((seeded / "partial").glob("*.pt"))) == 1

"""Does averaging a pair with its left-right flip help template matching? (docs/results.md)

Flipping both images of a pair shows the mirrored object under the poses ``S R M`` (``S =
diag(-1, 1, 1)`` in the OpenCV camera, ``M`` a reflection of the object), so the flipped pair's
relative rotation is ``S R_query_ref S`` whatever the reference pose. Template ``j`` of the pair
is therefore template ``S R_j S`` of the flipped pair: this predicts both banks (the flipped
reference's with the conjugated rotations), and compares top-1 Acc30 of the pair alone, of the
flipped pair alone and of the summed distances, in the elevation-hint setting (true reference
elevation, 337 templates). Twice the bank cost of one reference.

    python scripts/flip_average_check.py --split novel_instances --ckpt nope_protocol

The data are the embedded evaluation splits (``data/quickstart``; ``python -m nope_pl render
--out data/quickstart --splits novel_instances,unseen --novel-instances 4 --unseen 5
--image-size 64``). Choose on ``novel_instances`` only: ``unseen`` is the final evaluation.
"""

from __future__ import annotations

import argparse
import time

import torch

from nope_pl.data.datamodule import PairDataModule
from nope_pl.inference.checkpoint import load_pose_module
from nope_pl.inference.shipped import is_shipped, materialize
from nope_pl.metrics.functional import geodesic_error_deg
from nope_pl.retrieval.bank import TemplateSet
from nope_pl.retrieval.estimate import build_reference_banks, match_pairs

#: the left-right image flip in the OpenCV camera frame (+x right)
FLIP = torch.diag(torch.tensor([-1.0, 1.0, 1.0]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ckpt", default="nope_protocol", help="a shipped model's name or a .ckpt")
    parser.add_argument("--split", default="novel_instances")
    parser.add_argument("--data-root", default="data/quickstart")
    parser.add_argument("--max-batches", type=int, default=None, help="stop early (a smoke check)")
    a = parser.parse_args(argv)
    torch.set_grad_enabled(False)
    model = load_pose_module(materialize(a.ckpt) if is_shipped(a.ckpt) else a.ckpt).eval()
    dm = PairDataModule(root=a.data_root, image_size=64, eval_splits=[a.split], eval_batch_size=125)
    dm.setup("test")
    dm.attach_latents(model.encoder, mirrored=True)  # batches carry the flipped views' latents
    hits = {"pair": 0, "flipped pair": 0, "summed distances": 0}
    n, start = 0, time.time()
    loaders = dm.test_dataloader()
    for i, batch in enumerate(loaders[0] if isinstance(loaders, list) else loaders):
        if a.max_batches is not None and i >= a.max_batches:
            break
        templates = model.templates(batch, "reference_frame_hint", 2)
        key = batch.object_idx * 100 + batch.view_idx[:, 0]
        mirrored = TemplateSet(FLIP @ templates.R_templates @ FLIP, templates.directions)
        d_pair = match_pairs(build_reference_banks(model.unet, batch.ref_latent, templates, key, 256),
                             batch.query_latent, 1).distances
        d_flip = match_pairs(build_reference_banks(model.unet, batch.ref_latent_mirror, mirrored, key, 256),
                             batch.query_latent_mirror, 1).distances
        rows = torch.arange(len(batch))
        for name, d in (("pair", d_pair), ("flipped pair", d_flip), ("summed distances", d_pair + d_flip)):
            R = templates.R_templates[rows, d.argmin(-1)]
            hits[name] += int((geodesic_error_deg(R, batch.R_query_ref) < 30).sum())
        n += len(batch)
        print(f"{n} pairs, {time.time() - start:.0f} s: "
              + ", ".join(f"{k} {100 * v / n:.1f}" for k, v in hits.items()), flush=True)
    print(f"{a.ckpt} {a.split} ({n} pairs), elevation hint, 337 templates, top-1 Acc30 (%): "
          + ", ".join(f"{k} {100 * v / n:.2f}" for k, v in hits.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

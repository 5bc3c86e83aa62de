"""Does scoring a template in both directions help template matching? (docs/results.md)

The U-Net predicts the query's latent from the reference and a relative rotation ``R``; it was
trained on pairs in both orders, so it can as well predict the reference's latent from the
query and ``R.T``. A template ``R`` that is right explains both: this check re-ranks the
forward top-``K`` of every pair by the sum of the two squared latent distances,
``||F(z_ref, R) - z_query||^2 + ||F(z_query, R.T) - z_ref||^2`` (equal weights, fixed before
any run: both are the same kind of distance on the same latents, each a mean over the latent's
elements) or by the backward distance alone, and compares top-1 / top-3 / top-5 Acc30 and the
top-1 flips (>= 150 deg) with the forward ranking alone, on the same pairs.
The reverse costs ``K`` U-Net passes per pair (the forward bank 337 per reference). The
backward distances are :func:`nope_pl.retrieval.two_way.backward_distances`, what
``NopeModule(two_way=K)`` and ``pose --two-way K`` use; this script also re-ranks by the
backward distance alone and for several ``K`` at once.

    python scripts/two_way_check.py --split novel_instances --ckpt nope_protocol
    python scripts/two_way_check.py --fold-run runs/unet_cv/<recipe>/fold0/cv/version_0 --k 40 --mirror
    python scripts/two_way_check.py --fold-run runs/unet_cv/<recipe>/fold0/cv/version_0 --objects 8

``--mirror`` adds the mirrored pair: both images flipped left-right show the mirror image of
the object, whose relative rotation is ``M R M`` with ``M = diag(-1, 1, 1)`` (a flip negates the
camera's x; ``R_query_ref`` is in camera frames), so the same U-Net gives two more distances
of each candidate, ``||F(z_ref', M R M) - z_query'||^2`` and ``||F(z_query', M R.T M) -
z_ref'||^2`` (primes: the flipped images' latents). Rows: the mirrored forward distance alone
(a check of the sign convention: it should rank about as well as the forward one) and the
four-way sum (forward + backward + both mirrored, equal weights), 2 K more U-Net passes per
query than two-way.

``--fold-run`` reads a fold of the U-Net cross-validation (``scripts/scaling/category_cv.py``)
on its held-out TRAINING categories (the first ``--objects`` objects of each, 5 x 5 pairs),
with the fold's last checkpoint: categories that U-Net never saw, without the unseen ones.

The data are the embedded evaluation splits (``data/quickstart``; ``python -m nope_pl render
--out data/quickstart --splits novel_instances,unseen --novel-instances 4 --unseen 5
--image-size 64``). Choose on ``novel_instances`` only: ``unseen`` is the final evaluation.
Figures are category means, as in Table 1 (symmetry-aware errors).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
import yaml

from nope_pl.data.datamodule import HELD_OUT, PairDataModule
from nope_pl.inference.checkpoint import load_pose_module
from nope_pl.inference.shipped import is_shipped, materialize
from nope_pl.lit.base import PosePrediction
from nope_pl.metrics import PoseErrorMetric
from nope_pl.retrieval.estimate import build_reference_banks, match_pairs
from nope_pl.retrieval.two_way import backward_distances, mirrored_directions

SETTINGS = ("benchmark", "reference_frame_hint")


def load(a):
    """The model, the data module and the split the check reads."""
    if a.fold_run:
        run = Path(a.fold_run)
        data = yaml.safe_load((run / "config.yaml").read_text())["data"]["init_args"]
        held_out = data.get("hold_out_categories") or []
        if not held_out:
            raise SystemExit(f"{run / 'config.yaml'}: holds out no category; not a fold run")
        model = load_pose_module(run / "checkpoints" / "last.ckpt", test_template_level=2).eval()
        dm = PairDataModule(root=data["root"], image_size=data.get("image_size", 64), serve_images=True,
                            eval_splits=[], hold_out_categories=held_out, hold_out_objects=a.objects,
                            eval_batch_size=125)
        split = HELD_OUT
    else:
        model = load_pose_module(materialize(a.ckpt) if is_shipped(a.ckpt) else a.ckpt).eval()
        dm = PairDataModule(root=a.data_root, image_size=64, eval_splits=[a.split], eval_batch_size=125)
        split = a.split
    dm.setup("test")
    dm.attach_latents(model.encoder, mirrored=a.mirror)
    return model, dm, split


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ckpt", default="nope_protocol", help="a shipped model's name or a .ckpt")
    parser.add_argument("--split", default="novel_instances")
    parser.add_argument("--data-root", default="data/quickstart")
    parser.add_argument("--fold-run", default=None, help="a fold's version dir (see above)")
    parser.add_argument("--objects", type=int, default=8, help="objects per held-out category")
    parser.add_argument("--k", type=int, nargs="+", default=[5, 10, 20, 40],
                        help="forward candidates re-ranked (the reverse is run for the largest)")
    parser.add_argument("--mirror", action="store_true",
                        help="also score the largest K's candidates on the pair flipped left-right")
    parser.add_argument("--max-batches", type=int, default=None, help="stop early (a smoke check)")
    parser.add_argument("--out", default=None, help="write the figures as JSON here")
    a = parser.parse_args(argv)
    torch.set_grad_enabled(False)
    model, dm, split = load(a)
    Kmax = max(a.k)
    rows = (["forward"] + [f"two-way top-{k}" for k in a.k]
            + [f"backward alone top-{k}" for k in a.k])
    if a.mirror:
        rows += [f"mirrored forward alone top-{Kmax}", f"four-way (+ mirrored) top-{Kmax}"]
    categories = dm.split_categories(split)
    lookup = dm.category_lookup(split)
    metrics = {s: {r: PoseErrorMetric(categories) for r in rows} for s in SETTINGS}
    n, start = 0, time.time()
    loader = dm.eval_dataloader(split)
    for i, batch in enumerate(loader):
        if a.max_batches is not None and i >= a.max_batches:
            break
        key = batch.object_idx * 100 + batch.view_idx[:, 0]
        B = len(batch)
        cats = lookup[batch.category_idx]
        for s in SETTINGS:
            templates = model.templates(batch, s, 2)
            banks = build_reference_banks(model.unet, batch.ref_latent, templates, key, 256)
            fwd = match_pairs(banks, batch.query_latent, Kmax)
            d_fwd = fwd.distances.gather(1, fwd.topk_idx)  # (B, Kmax), best first
            d_rev = backward_distances(model.unet, batch.ref_latent, batch.query_latent, fwd.topk_R)
            if a.mirror:
                d_mfwd, d_mrev = mirrored_directions(
                    model.unet, batch.ref_latent_mirror, batch.query_latent_mirror, fwd.topk_R
                )
            for r in rows:
                if r == "forward":
                    order = torch.arange(Kmax).expand(B, Kmax)
                elif r.startswith("mirrored forward alone"):
                    order = d_mfwd.argsort(1)
                elif r.startswith("four-way"):
                    order = (d_fwd + d_rev + d_mfwd + d_mrev).argsort(1)
                else:
                    k = int(r.rsplit("-", 1)[1])
                    score = d_rev[:, :k] + (d_fwd[:, :k] if r.startswith("two-way") else 0)
                    order = torch.cat([score.argsort(1), torch.arange(k, Kmax).expand(B, Kmax - k)], 1)
                R = fwd.topk_R.gather(1, order[..., None, None].expand(B, Kmax, 3, 3))[:, :5]
                prediction = PosePrediction(R_topk=R, scores=-d_fwd.gather(1, order)[:, :5])
                metrics[s][r].update(model.errors_deg(batch, prediction), cats)
        n += B
        print(f"{n} pairs, {time.time() - start:.0f} s", flush=True)
    table = {}
    for s in SETTINGS:
        table[s] = {}
        for r in rows:
            m = metrics[s][r].compute().category_mean
            table[s][r] = {"top1": round(m[1].acc_pct[30.0], 2), "top3": round(m[3].acc_pct[30.0], 2),
                           "top5": round(m[5].acc_pct[30.0], 2), "median": round(m[1].median_deg, 2),
                           "flips": round(m[1].flip_pct, 2)}
    what = a.fold_run or a.ckpt
    print(f"\n{what} {split} ({n} pairs, {', '.join(categories)}), 337 templates, Acc30 (%), category mean")
    print("| setting | ranking | top-1 | top-3 | top-5 | top-1 median | top-1 flips |\n|---|---|---|---|---|---|---|")
    for s in SETTINGS:
        for r in rows:
            t = table[s][r]
            print(f"| {s} | {r} | {t['top1']:.2f} | {t['top3']:.2f} | {t['top5']:.2f} | {t['median']:.1f} "
                  f"| {t['flips']:.2f} |")
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps({"model": what, "split": split, "categories": categories, "pairs": n,
                                           "seconds": round(time.time() - start), "table": table},
                                          indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

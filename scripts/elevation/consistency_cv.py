"""Exploration: the reference elevation read from the U-Net's own predictions of the object.

The elevation head reads one image, and on categories it never saw it errs by a per-category
bias. The U-Net predicts how the reference object looks after any relative rotation; which of
those predicted views is "above" or "below" the reference depends on the reference elevation.
For a hypothesis ``e`` of the reference elevation, the template of relative rotation ``R_j``
puts the camera at elevation ``e_j(e)``; if the head, reading the PREDICTED latent of that
template, agrees that it shows the object from ``e_j(e)``, the hypothesis is consistent. So

    log p(e | ref) = log p_head(e | reference) + lambda * mean_j log p_head(e_j(e) | predicted_j)

over the full-sphere templates whose ``e_j(e)`` lies in the head's range [0, 90]. ``lambda = 0``
is the head alone. Each fold pairs the fold's U-Net with the fold's head (neither saw its
held-out categories) and reads the held-out categories' views (the first ``--objects`` objects
of each, all 10 views), against their true elevations.

    python scripts/elevation/consistency_cv.py heldout8 --unet objects500+composites \
        --head composites_steps2x --objects 8

Writes ``docs/results/elevation_cv/consistency_<name>.{json,md}``; trains nothing.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
import yaml

from nope_pl.atomic import atomic_write_text
from nope_pl.data.datamodule import HELD_OUT
from nope_pl.geometry import camera_polar_deg
from nope_pl.geometry.viewpoints import assumed_reference_rotation
from nope_pl.inference.checkpoint import load_pose_module
from nope_pl.models.elevation import load_head
from nope_pl.progress import progress_iter
from nope_pl.retrieval.bank import reference_frame_templates
from nope_pl.sweeps.category_cv import category_folds, elevation_views, fold_version_dir

ROOT = Path(__file__).resolve().parents[2]
LAMBDAS = (0.0, 0.5, 1.0, 2.0, 4.0)


@torch.no_grad()
def predicted_probabilities(unet, head, latents: torch.Tensor, R: torch.Tensor, chunk: int = 2048) -> torch.Tensor:
    """(V, N, bins): the head's distribution for the U-Net's predicted latent of every view
    after every template rotation ``R`` (N, 3, 3)."""
    V, N = len(latents), len(R)
    out = []
    items = latents.repeat_interleave(N, 0)
    rots = R.repeat(V, 1, 1)
    for s in progress_iter(range(0, V * N, chunk), desc="predicted views", unit="chunk"):
        out.append(head.probabilities(unet(items[s:s + chunk], rots[s:s + chunk]).float()))
    return torch.cat(out).view(V, N, -1)


def implied_elevations(R: torch.Tensor, hypotheses_deg: torch.Tensor) -> torch.Tensor:
    """(H, N): the query camera's elevation for template ``R_j`` (R_query_ref) when the
    reference camera stands at each hypothesised elevation (azimuth 0, no roll)."""
    out = []
    for e in hypotheses_deg.tolist():
        R_ref = assumed_reference_rotation(90.0 - e, dtype=R.dtype)
        out.append(90.0 - camera_polar_deg(R @ R_ref))
    return torch.stack(out)


def consistency_log_likelihood(pred_prob: torch.Tensor, implied: torch.Tensor, max_deg: float) -> torch.Tensor:
    """(V, H): mean over the templates in range of log p_head(implied elevation | predicted)."""
    bins = pred_prob.shape[-1]
    step = max_deg / bins
    valid = (implied >= 0) & (implied <= max_deg)  # (H, N)
    idx = (implied / step).floor().clamp(0, bins - 1).long()  # (H, N)
    logp = pred_prob.clamp_min(1e-6).log()  # (V, N, bins)
    picked = torch.gather(logp[:, None].expand(-1, len(implied), -1, -1), 3,
                          idx[None, :, :, None].expand(len(logp), -1, -1, 1))[..., 0]  # (V, H, N)
    return (picked * valid).sum(-1) / valid.sum(-1).clamp_min(1)


def fold_row(k: int, held_out: list[str], a) -> dict:
    unet_run = fold_version_dir(ROOT, "unet_cv", a.unet, k)
    head_run = fold_version_dir(ROOT, "elevation_cv", a.head, k)
    model = load_pose_module(unet_run / "checkpoints" / "last.ckpt").eval()
    head, _ = load_head(head_run / "elevation_head", model.encoder.fingerprint)
    data = yaml.safe_load((head_run / "config.yaml").read_text())["data"]["init_args"]
    views = elevation_views(data, ROOT, held_out, HELD_OUT, hold_out_objects=a.objects)
    templates = reference_frame_templates(a.level)  # the full sphere around the reference
    R = templates.R_templates.float()
    print(f"fold {k}: {', '.join(held_out)}: {len(views.latents)} views x {len(R)} templates", flush=True)
    prior = (head.probabilities(views.latents) + head.probabilities(views.mirror_latents)) / 2
    pred = predicted_probabilities(model.unet, head, views.latents, R)
    hyp = head.centres_deg.float()
    ll = consistency_log_likelihood(pred, implied_elevations(R, hyp), head.config.max_deg)
    row = {"fold": k, "held_out_categories": held_out, "views": len(views.latents)}
    for lam in LAMBDAS:
        logpost = prior.clamp_min(1e-8).log() + lam * ll
        post = torch.softmax(logpost, -1)
        est = head.estimate_from_prob(post)
        err = est.elevation_deg - views.elevation_deg
        row[f"lambda {lam:g}"] = {"mae_deg": round(float(err.abs().mean()), 2),
                                  "within10_pct": round(float(100 * (err.abs() <= 10).float().mean()), 1),
                                  "rms_error_over_std": round(float((err / est.std_deg.clamp_min(1e-3)).pow(2).mean().sqrt()), 2)}
    alone = head.estimate_from_prob(torch.softmax(ll, -1))
    row["consistency alone"] = {"mae_deg": round(float((alone.elevation_deg - views.elevation_deg).abs().mean()), 2)}
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("name")
    p.add_argument("--unet", required=True)
    p.add_argument("--head", required=True)
    p.add_argument("--objects", type=int, default=8)
    p.add_argument("--level", type=int, default=1, help="full-sphere template level (1: 162 templates)")
    p.add_argument("--folds", type=int, default=4)
    p.add_argument("--out", default=str(ROOT / "docs" / "results" / "elevation_cv"))
    a = p.parse_args(argv)
    rows = []
    for k, held_out in enumerate(category_folds(a.folds)):
        rows.append(fold_row(k, held_out, a))
        print(json.dumps(rows[-1]), flush=True)
    keys = [key for key in rows[0] if key.startswith("lambda") or key == "consistency alone"]
    mean = {key: round(sum(r[key]["mae_deg"] for r in rows) / len(rows), 2) for key in keys}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"consistency_{a.name}.json"
    atomic_write_text(path, json.dumps({"name": a.name, "unet": a.unet, "head": a.head, "objects": a.objects,
                                        "level": a.level, "folds": rows, "mean_mae_deg": mean}, indent=2) + "\n")
    lines = [f"# Reference elevation from the U-Net's predicted views: `{a.name}`", "",
             f"U-Net folds `{a.unet}`, head folds `{a.head}` (prior read with the mirror average); "
             f"{a.objects} objects per held-out category, 10 views each; full-sphere templates at level {a.level}. "
             "MAE in degrees.", "",
             "| reading | " + " | ".join(f"fold {r['fold']}" for r in rows) + " | mean |",
             "|---|" + "---|" * (len(rows) + 1)]
    for key in keys:
        lines.append(f"| {key} | " + " | ".join(f"{r[key]['mae_deg']:.2f}" for r in rows) + f" | **{mean[key]:.2f}** |")
    atomic_write_text(path.with_suffix(".md"), "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

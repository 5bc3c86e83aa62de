"""Does the distribution expose the answers it gets wrong? (docs/results.md, "What the
distribution tells")

NOPE's distribution over templates comes with an ambiguity summary (:mod:`nope_pl.retrieval.
ambiguity`): its distinct modes (peaks at least 30 degrees apart with at least a quarter of the
strongest peak's mass) and ``is_ambiguous`` (two modes or more). ``pose`` reports both, and a user
is told to read a second mode as the alternative answer. This check measures, on the pairs of a
split, with the ranking ``test`` and ``pose`` use (two-way top-40 + the mirrored pair, unless
told otherwise):

- how often a pair is flagged ambiguous, and top-1 Acc30 among flagged and unflagged pairs (is
  the flag a warning worth heeding?);
- how often the truth is within 30 degrees of one of the modes (mode recall), and, among the
  wrong top-1 answers and the front/back flips (>= 150 degrees), how often the flag was raised
  and how often another mode was the right answer;
- top-k Acc30 of k *distinct* hypotheses (the ranked candidates, each at least 30 degrees from
  every better-ranked one kept; plain geodesic, the symmetry unknown at inference) beside the
  paper's top-k (the k best templates, often neighbours of one another);
- how well per-pair statistics separate right from wrong top-1 answers (:data:`CONFIDENCES`,
  AUROC), and top-1 Acc30 per quarter of the pairs by ``pose.json``'s ``score`` and
  ``confidence``.

The paper's Table 1 and issue #10's goals use the k best templates; the distinct top-k is what a
user reading several hypotheses gets, reported beside it, never instead of it. Figures: top-k
rows are category means (as Table 1); the ambiguity rows pool the split's pairs (counts given).

    python scripts/ambiguity_check.py --ckpt nope_protocol --split unseen --out docs/results/shipped/ambiguity_nope_protocol_unseen.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from nope_pl.data.datamodule import PairDataModule
from nope_pl.inference.checkpoint import load_pose_module
from nope_pl.inference.shipped import is_shipped, materialize
from nope_pl.lit.base import PosePrediction
from nope_pl.metrics import PoseErrorMetric
from nope_pl.retrieval import AmbiguityConfig, distinct_candidates, distinct_confidence
from nope_pl.retrieval.estimate import match_pairs
from nope_pl.retrieval.two_way import rescore_two_way
from nope_pl.runtime import bank_torch_dtype

SETTING = "benchmark"
SEPARATION_DEG = AmbiguityConfig.min_separation_deg  # the mode rule's, the Acc30 tolerance
#: per-pair statistics that could say how far to trust the top-1 (higher: more likely right),
#: judged by how well each separates right from wrong top-1 answers (AUROC; 0.5: not at all):
#: the top-1 probability (pose.json "score"), the top mode's mass, the log-probability margin of
#: the top-1 over the best distinct alternative (>= 30 degrees away) and that margin in distance
#: units (x the temperature), the top-1's forward latent distance (negated: how well it fits),
#: and not being flagged ambiguous
CONFIDENCES = ("score", "top mode mass", "distinct margin", "distinct margin x T", "fit", "unflagged")
#: the one pose.json reports as "confidence" (PoseResult.confidence), chosen by the rule of
#: docs/results.md on nope_protocol's novel instances (AUROC 0.830, the next 0.817)
CONFIDENCE = "distinct margin x T"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ckpt", default="nope_protocol", help="a shipped model's name or a .ckpt")
    parser.add_argument("--split", default="novel_instances")
    parser.add_argument("--data-root", default="data/quickstart")
    parser.add_argument("--candidates", type=int, default=40, help="ranked candidates kept (two-way K)")
    parser.add_argument("--no-mirror-pair", action="store_true", help="two-way alone")
    parser.add_argument("--baseline-only", action="store_true",
                        help="only the no-image rows (random templates; no U-Net pass)")
    parser.add_argument("--seed", type=int, default=0, help="of the random-template rows")
    parser.add_argument("--max-batches", type=int, default=None, help="stop early (a smoke check)")
    parser.add_argument("--out", default=None, help="write the figures as JSON here")
    a = parser.parse_args(argv)
    torch.set_grad_enabled(False)
    model = load_pose_module(materialize(a.ckpt) if is_shipped(a.ckpt) else a.ckpt).eval()
    model.mirror_pair = model.mirror_pair and not a.no_mirror_pair
    dm = PairDataModule(root=a.data_root, image_size=64, eval_splits=[a.split], eval_batch_size=125)
    dm.setup("test")
    dm.attach_latents(model.encoder, mirrored=model.mirror_pair and not a.baseline_only)
    categories = dm.split_categories(a.split)
    lookup = dm.category_lookup(a.split)
    names = ("random templates (no images)", "random distinct templates (no images)")
    if not a.baseline_only:
        names = ("paper top-k", "distinct top-k", *names)
    topk = {name: PoseErrorMetric(categories) for name in names}
    gen = torch.Generator().manual_seed(a.seed)
    pooled: dict[str, list[torch.Tensor]] = {"top1": [], "modes": [], "mode_hit": [], "second_mode_hit": [],
                                             **{name: [] for name in CONFIDENCES}}
    dtype = bank_torch_dtype(model.resolved_bank_dtype())
    K, n, start = a.candidates, 0, time.time()
    for i, batch in enumerate(dm.eval_dataloader(a.split)):
        if a.max_batches is not None and i >= a.max_batches:
            break
        B = len(batch)
        cats = lookup[batch.category_idx]
        # no images: K templates in a random order (the same pairs, the same templates)
        R_all = model.templates(batch, SETTING, 2).R_templates  # (B, N, 3, 3)
        order = torch.rand(B, R_all.shape[1], generator=gen).argsort(1)[:, :K]
        R_random = R_all.gather(1, order[..., None, None].expand(B, K, 3, 3))
        errors = model.errors_deg(batch, PosePrediction(R_topk=R_random, scores=-order.float()))
        topk["random templates (no images)"].update(errors[:, :5], cats)
        topk["random distinct templates (no images)"].update(
            errors.gather(1, distinct_candidates(R_random, 5)), cats)
        n += B
        if a.baseline_only:
            continue
        ref, query = model.latents(batch)
        banks = model.reference_banks(batch, ref, SETTING)
        grid = banks.bank.directions
        grid = grid[banks.inverse] if grid.dim() == 3 else grid
        result = match_pairs(banks, query, K, "auto" if model.temperature is None else model.temperature)
        mirror = ((model.mirrored_latent(batch, "ref"), model.mirrored_latent(batch, "query"))
                  if model.mirror_pair else None)
        result = rescore_two_way(model.unet, ref, query, result, grid, K, model.chunk_size, dtype, mirror=mirror)
        errors = model.errors_deg(batch, PosePrediction(R_topk=result.topk_R, scores=result.topk_scores))
        topk["paper top-k"].update(errors[:, :5], cats)
        topk["distinct top-k"].update(errors.gather(1, distinct_candidates(result.topk_R, 5)), cats)
        # the modes' rotations: template indices into each pair's bank (padded with -1)
        idx = result.ambiguity.mode_indices
        valid = idx >= 0
        R_modes = R_all.gather(1, idx.clamp(min=0)[..., None, None].expand(*idx.shape, 3, 3))
        mode_err = model.errors_deg(batch, PosePrediction(R_topk=R_modes, scores=idx.float()))
        mode_err = torch.where(valid, mode_err, torch.inf)
        pooled["top1"].append(errors[:, 0])
        # candidate confidences of the top-1 (CONFIDENCES; higher: more likely right)
        top1 = result.topk_idx[:, :1]
        distinct2 = result.topk_idx.gather(1, distinct_candidates(result.topk_R, 2))
        confidence = distinct_confidence(result.log_prob, distinct2, result.temperature)
        pooled["score"].append(result.topk_scores[:, 0].float())
        pooled["top mode mass"].append(result.ambiguity.mode_mass[:, 0].float())
        pooled["distinct margin"].append((confidence / result.temperature).float())
        pooled["distinct margin x T"].append(confidence.float())  # PoseResult.confidence
        pooled["fit"].append(-result.distances.gather(1, top1)[:, 0].float())
        pooled["unflagged"].append((~result.ambiguity.is_ambiguous).float())
        pooled["modes"].append(result.ambiguity.num_modes)
        pooled["mode_hit"].append((mode_err <= 30).any(1))
        pooled["second_mode_hit"].append((mode_err[:, 1:] <= 30).any(1))
        print(f"{n} pairs, {time.time() - start:.0f} s", flush=True)
    table = {}
    for name, metric in topk.items():
        m = metric.compute().category_mean
        table[name] = {f"top{k}": round(m[k].acc_pct[30.0], 2) for k in (1, 3, 5)}
    ranking = ("none (no images)" if a.baseline_only
               else f"two-way top-{K}" + (" + mirrored pair" if model.mirror_pair else ""))
    print(f"\n{a.ckpt} {a.split} ({n} pairs), {SETTING}, 337 templates, {ranking}")
    print("| hypotheses | top-1 Acc30 | top-3 | top-5 |\n|---|---|---|---|")
    for name, t in table.items():
        print(f"| {name} | {t['top1']:.2f} | {t['top3']:.2f} | {t['top5']:.2f} |")
    record = {"model": a.ckpt, "split": a.split, "pairs": n, "setting": SETTING, "ranking": ranking,
              "separation_deg": SEPARATION_DEG, "seed": a.seed, "topk_category_mean": table}
    if not a.baseline_only:
        record.update(ambiguity_rows(pooled))
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(record, indent=1) + "\n")
    return 0


def ambiguity_rows(pooled: dict[str, list[torch.Tensor]]) -> dict:
    """The ambiguity summary's figures over the pooled pairs (printed, and returned)."""
    p = {name: torch.cat(v) for name, v in pooled.items()}
    flagged = p["modes"] >= 2
    right = p["top1"] <= 30
    wrong, flips = ~right, p["top1"] >= 150

    def pct(mask: torch.Tensor, of: torch.Tensor) -> dict:
        return {"pct": round(100.0 * float(mask[of].float().mean()) if of.any() else float("nan"), 1),
                "of": int(of.sum())}

    ambiguity = {
        "flagged ambiguous (2+ modes)": pct(flagged, torch.ones_like(flagged)),
        "top-1 Acc30 of flagged pairs": pct(right, flagged),
        "top-1 Acc30 of unflagged pairs": pct(right, ~flagged),
        "mode recall (truth within 30 deg of a mode)": pct(p["mode_hit"], torch.ones_like(flagged)),
        "wrong top-1: flagged ambiguous": pct(flagged, wrong),
        "wrong top-1: another mode right": pct(p["second_mode_hit"], wrong),
        "flipped top-1 (>= 150 deg): flagged ambiguous": pct(flagged, flips),
        "flipped top-1 (>= 150 deg): another mode right": pct(p["second_mode_hit"], flips),
    }
    print("\n| ambiguity summary (pooled pairs) | % | of pairs |\n|---|---|---|")
    for name, v in ambiguity.items():
        print(f"| {name} | {v['pct']:.1f} | {v['of']} |")
    # pose.json's "score" and "confidence": Acc30 per quarter of the pairs by each
    by_quarter = {}
    for name in ("score", CONFIDENCE):
        edges = torch.quantile(p[name], torch.tensor([0.25, 0.5, 0.75]))
        quarter = torch.bucketize(p[name], edges)
        rows = by_quarter[name] = []
        print(f"\n| top-1 {name}, quarter (pooled pairs) | range | top-1 Acc30 | pairs |\n|---|---|---|---|")
        for q in range(4):
            of = quarter == q
            lo, hi = float(p[name][of].min()), float(p[name][of].max())
            rows.append({"quarter": q + 1, "min": round(lo, 5), "max": round(hi, 5), **pct(right, of)})
            print(f"| {q + 1} (lowest first) | {lo:.4f}-{hi:.4f} | {rows[-1]['pct']:.1f} | {rows[-1]['of']} |")
    from torchmetrics.functional.classification import binary_auroc

    auroc = {name: round(float(binary_auroc(p[name], right.long())), 3) for name in CONFIDENCES}
    print("\n| confidence of the top-1 | AUROC, right vs wrong (0.5: none) |\n|---|---|")
    for name, v in auroc.items():
        print(f"| {name} | {v:.3f} |")
    return {"ambiguity_pooled": ambiguity, "mean_modes": round(float(p["modes"].float().mean()), 3),
            "acc30_by_quarter": by_quarter, "confidence_auroc": auroc}


if __name__ == "__main__":
    raise SystemExit(main())

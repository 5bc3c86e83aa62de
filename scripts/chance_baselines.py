"""Prior-only reference points for Table 1: what a model that ignores the images scores.

- ``identity``: always answers "no rotation" (query camera = reference camera).
- ``random template``: a uniformly random template of the benchmark grid (level 2, 337 views
  placed with the reference's true pose, as NOPE's benchmark setting), averaged over
  ``--draws`` draws.

Same pairs (5 x 5 per object), same symmetry-aware error and the same category mean as
``python -m nope_pl test``. Prints top-1 Acc30 / median per split; nothing is written.

    .venv/bin/python scripts/chance_baselines.py --root data/quickstart
"""

from __future__ import annotations

import argparse

import torch

from nope_pl.data.dataset import VIEWS_PER_KIND, read_split
from nope_pl.geometry import relative_rotation
from nope_pl.metrics.functional import accuracy_pct, median_error_deg, pose_error_deg_from_symmetry
from nope_pl.retrieval import benchmark_templates


def split_scores(root: str, split: str, draws: int, seed: int) -> dict[str, tuple[float, float]]:
    index = read_split(root, split)
    gen = torch.Generator().manual_seed(seed)
    per_category: dict[str, dict[str, list[torch.Tensor]]] = {}
    for o, record in enumerate(index.records):
        R = index.T_cam_obj[o, :, :3, :3]  # (10, 3, 3) float64
        ref_v, query_v = torch.meshgrid(torch.arange(VIEWS_PER_KIND), torch.arange(VIEWS_PER_KIND) + VIEWS_PER_KIND,
                                        indexing="ij")
        R_ref, R_query = R[ref_v.flatten()], R[query_v.flatten()]
        R_gt = relative_rotation(R_query, R_ref)  # (25, 3, 3)
        identity = torch.eye(3, dtype=R.dtype).expand_as(R_gt)
        templates = benchmark_templates(R_ref, level=2).R_templates  # (25, N, 3, 3)
        pick = torch.randint(templates.shape[1], (len(R_gt), draws), generator=gen)
        random_R = torch.gather(templates, 1, pick[..., None, None].expand(-1, -1, 3, 3))
        errors = {
            "identity": pose_error_deg_from_symmetry(identity, R_gt, R_ref, record.symmetry),
            "random template": pose_error_deg_from_symmetry(random_R, R_gt, R_ref, record.symmetry).flatten(),
        }
        bucket = per_category.setdefault(record.category_name, {k: [] for k in errors})
        for name, e in errors.items():
            bucket[name].append(e.float())
    scores = {}
    for name in ("identity", "random template"):
        acc = [float(accuracy_pct(torch.cat(b[name]), 30.0)) for b in per_category.values()]
        med = [float(median_error_deg(torch.cat(b[name]))) for b in per_category.values()]
        scores[name] = (sum(acc) / len(acc), sum(med) / len(med))
    return scores


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--root", default="data/quickstart")
    p.add_argument("--splits", nargs="+", default=["novel_instances", "unseen"])
    p.add_argument("--draws", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    print("| baseline | split | top-1 Acc30 (%) | top-1 median (deg) |\n|---|---|---|---|")
    for split in args.splits:
        for name, (acc, med) in split_scores(args.root, split, args.draws, args.seed).items():
            print(f"| {name} | {split} (category mean) | {acc:.1f} | {med:.1f} |")


if __name__ == "__main__":
    main()

"""One picture of every U-Net candidate judged by the held-out-category cross-validation.

    .venv/bin/python scripts/scaling/plot_cv.py

Reads every record ``docs/results/unet_cv/<recipe>.json`` (written by
``scripts/scaling/category_cv.py``). A candidate's baseline is the recorded recipe whose configs
are the candidate's without its last overlay (how ``scripts/scaling/cv_candidate.sh`` composes
them). For each candidate: the change of held-out top-1 Acc30 against its baseline on each fold
(dots) and their mean (bar), beside the adoption rule's +1.0 point. Writes
``docs/results/unet_cv/candidates.png`` and prints the numbers it drew.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parents[2] / "docs" / "results" / "unet_cv"
KEY = "val/held_out/mean/top1/acc30"
RULE = 1.0  # the adoption rule's margin (docs/results.md), points of mean held-out top-1


def candidates(records: dict[str, dict]) -> list[tuple[str, str, dict[int, float]]]:
    """(candidate, baseline, {fold: candidate - baseline}) for every record with a recorded
    baseline, in the order the records were made (by their folds' held-out categories, then name)."""
    by_configs = {tuple(r["configs"]): name for name, r in records.items()}
    out = []
    for name, r in records.items():
        base = by_configs.get(tuple(r["configs"][:-1]))
        if base is None:
            continue
        base_folds = {f["fold"]: f[KEY] for f in records[base]["folds"]}
        deltas = {f["fold"]: f[KEY] - base_folds[f["fold"]]
                  for f in r["folds"] if f["fold"] in base_folds}
        out.append((name, base, deltas))
    return out


def main() -> int:
    records = {p.stem: json.loads(p.read_text()) for p in sorted(HERE.glob("*.json"))}
    rows = candidates(records)
    if not rows:
        raise SystemExit(f"{HERE}: no candidate with a recorded baseline")
    fig, ax = plt.subplots(figsize=(8, 0.55 * len(rows) + 1.6))
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    for y, (name, base, deltas) in enumerate(rows):
        mean = sum(deltas.values()) / len(deltas)
        ax.barh(y, mean, color="0.8", height=0.6)
        for k, d in deltas.items():
            ax.plot(d, y, "o", color=colours[k % len(colours)], ms=6)
        note = "" if len(deltas) == 4 else f" ({len(deltas)} folds)"
        print(f"{name} vs {base}: mean {mean:+.2f}{note}; folds " +
              ", ".join(f"{k}: {d:+.2f}" for k, d in sorted(deltas.items())))
    for k, c in enumerate(colours):
        cats = next((f["held_out_categories"] for r in records.values() for f in r["folds"] if f["fold"] == k), [])
        ax.plot([], [], "o", color=c, label=f"fold {k} ({', '.join(cats)})")
    ax.axvline(0, color="k", lw=0.8)
    ax.axvline(RULE, color="tab:green", ls="--", lw=1, label=f"rule: mean >= +{RULE:g}")
    ax.set_yticks(range(len(rows)), [f"{n}\nvs {b}" for n, b, _ in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("held-out categories: top-1 Acc30 change against the baseline (points)")
    ax.set_title("U-Net candidates, training categories held out (bar: mean of the folds)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path = HERE / "candidates.png"
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

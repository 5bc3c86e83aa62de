"""One picture of every U-Net candidate judged by the held-out-category cross-validation.

    .venv/bin/python scripts/scaling/plot_cv.py
    .venv/bin/python scripts/scaling/plot_cv.py --curve objects500+composites+steps2x

Reads every record ``docs/results/unet_cv/<recipe>.json`` (written by
``scripts/scaling/category_cv.py``). A candidate's baseline is the recorded recipe whose configs
are the candidate's without its last overlay (how ``scripts/scaling/cv_candidate.sh`` composes
them). For each candidate: the change of held-out top-1 Acc30 against its baseline on each fold
(dots) and their mean (bar), beside the adoption rule's +1.0 point (seed re-runs are left out:
they measure training noise, not a factor). Writes
``docs/results/unet_cv/candidates.png`` and prints the numbers it drew.

``--curve CANDIDATE``: the held-out top-1 Acc30 of every validation of the candidate's folds
and of its baseline's against the step (for a steps factor: where the curve goes), read from the
folds' ``metrics.csv`` under ``runs/unet_cv/`` and written to ``<candidate>_curve.csv`` (committed:
``--curve`` redraws a fold from it when that fold's runs are gone; a baseline whose runs are gone is read from
its own committed ``<baseline>_curve.csv``) and ``<candidate>_curve.png``.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
HERE = REPO / "docs" / "results" / "unet_cv"
KEY = "val/held_out/mean/top1/acc30"
RULE = 1.0  # the adoption rule's margin (docs/results.md), points of mean held-out top-1


def candidates(records: dict[str, dict]) -> list[tuple[str, str, dict[int, float]]]:
    """(candidate, baseline, {fold: candidate - baseline}) for every record with a recorded
    baseline, in the order of ``records`` (the records' file names, sorted)."""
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


def fold_curves(recipe: str) -> list[tuple[int, int, float]]:
    """(fold, step, held-out top-1 Acc30) of every validation logged by the recipe's folds."""
    from nope_pl.lit.resume import read_metrics_history
    from nope_pl.sweeps.category_cv import fold_version_dir

    return [(k, row["step"] + 1, round(row[KEY], 2)) for k in range(4)
            for row in read_metrics_history(fold_version_dir(REPO, "unet_cv", recipe, k))
            if KEY in row]


def committed_curve(table: Path) -> list[tuple[str, int, int, float]]:
    """The rows of a committed ``<candidate>_curve.csv`` (none if it is not there)."""
    if not table.is_file():
        return []
    with table.open() as f:
        return [(r["recipe"], int(r["fold"]), int(r["step"]), float(r["held_out_top1_acc30"]))
                for r in csv.DictReader(f)]


def plot_curve(candidate: str, records: dict[str, dict]) -> None:
    base = next((b for n, b, _ in candidates(records) if n == candidate), None)
    if base is None:
        raise SystemExit(f"{candidate}: no record with a recorded baseline in {HERE}")
    table = HERE / f"{candidate}_curve.csv"
    rows = []
    for name in (base, candidate):
        # fold by fold: from the runs; else from a committed table that has the fold (a study
        # that spans machines has some folds' runs here and the others' only in git)
        live = [(name, k, step, acc) for k, step, acc in fold_curves(name)]
        kept = []
        for committed in (table, HERE / f"{name}_curve.csv"):
            kept = kept or [row for row in committed_curve(committed) if row[0] == name]
        live_folds = {row[1] for row in live}
        rows += sorted(live + [row for row in kept if row[1] not in live_folds])
    if not rows:
        raise SystemExit(f"no metrics.csv under runs/unet_cv/ for {candidate} or {base}, and no {table}")
    with table.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["recipe", "fold", "step", "held_out_top1_acc30"])
        w.writerows(rows)
    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    # only the folds the candidate has (a partial one, e.g. a seed re-run of one fold, is drawn
    # against those folds of its baseline alone)
    folds = sorted({k for n, k, _, _ in rows if n == candidate})
    for name, style in ((base, "--"), (candidate, "-")):
        for k in folds:
            pts = sorted((s, a) for n, kk, s, a in rows if n == name and kk == k)
            if pts:
                ax.plot(*zip(*pts, strict=True), style, marker="o", color=colours[k], ms=4,
                        label=f"fold {k}, {'baseline' if name == base else 'candidate'}")
        print(f"{name}: " + "; ".join(f"fold {k} " + ", ".join(f"{s}: {a:.2f}" for n, kk, s, a in sorted(rows)
                                                                if n == name and kk == k) for k in range(4)))
    ax.set_xlabel("training step")
    ax.set_ylabel("held-out categories, top-1 Acc30 (%)")
    ax.set_title(f"{candidate} (solid)\nvs {base} (dashed)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(HERE / f"{candidate}_curve.png", dpi=120)
    print(f"wrote {table} and {HERE / f'{candidate}_curve.png'}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--curve", metavar="CANDIDATE", help="the held-out curve of one candidate against its baseline")
    a = p.parse_args(argv)
    records = {p.stem: json.loads(p.read_text()) for p in sorted(HERE.glob("*.json"))}
    if a.curve:
        plot_curve(a.curve, records)
        return 0
    # a seed re-run (last overlay configs/scaling/seed*.yaml) measures training noise, not a
    # factor: it is read in docs/results.md ("Training noise of one fold"), not drawn as a candidate
    rows = [row for row in candidates(records)
            if not Path(records[row[0]]["configs"][-1]).name.startswith("seed")]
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

"""Cross-validation of an elevation-head recipe over the TRAINING categories.

The question for a head meant for new categories is how well it reads the elevation of a
category it never saw. The benchmark's unseen categories must not answer it (they are for the
final evaluation only), so this holds out a quarter of the 13 training categories at a time
(``data.hold_out_categories``), trains the recipe on the rest and measures the head on the
held-out categories' objects (the ``held_out`` split). The mean over the folds is the figure a
recipe is chosen by.

    python scripts/elevation/category_cv.py NAME --config configs/elevation/protocol.yaml \
        --config configs/elevation/protocol_objects500.yaml [--config OVERLAY ...]

Each fold runs ``python -m nope_pl fit`` in ``runs/elevation_cv/NAME/fold<k>/`` and is skipped
when its head exists, so an interrupted study resumes. Writes
``docs/results/elevation_cv/NAME.{json,md}``.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

from nope_pl.render import TRAIN_CATEGORIES

ROOT = Path(__file__).resolve().parents[2]


def folds(n: int) -> list[list[str]]:
    """The training categories dealt round-robin into ``n`` folds (fixed, not tuned)."""
    cats = list(TRAIN_CATEGORIES)
    return [cats[k::n] for k in range(n)]


def last_val(metrics_csv: Path) -> dict[str, float]:
    """The last logged value of every validation column of a CSVLogger file."""
    out: dict[str, float] = {}
    with metrics_csv.open() as f:
        for row in csv.DictReader(f):
            for key, value in row.items():
                if key.startswith("val/") and value not in ("", None):
                    out[key] = float(value)
    return out


def run_fold(name: str, configs: list[str], k: int, held_out: list[str], py: str) -> dict:
    fold_dir = ROOT / "runs" / "elevation_cv" / name / f"fold{k}"
    head = fold_dir / "cv" / "version_0" / "elevation_head.json"
    if not head.is_file():
        fold_dir.mkdir(parents=True, exist_ok=True)
        overlay = fold_dir / "overlay.yaml"
        overlay.write_text(
            "trainer:\n"
            f"  default_root_dir: {fold_dir}\n"
            "  logger:\n"
            "    - class_path: lightning.pytorch.loggers.CSVLogger\n"
            f"      init_args: {{save_dir: {fold_dir}, name: cv, version: 0}}\n"
            "data:\n"
            "  init_args:\n"
            "    eval_splits: [novel_instances]\n"  # the benchmark's unseen split stays out
            f"    hold_out_categories: {json.dumps(held_out)}\n"
        )
        cmd = [py, "-m", "nope_pl", "fit", *sum((["--config", c] for c in configs), []),
               "--config", str(overlay)]
        print(f"fold {k}: holding out {', '.join(held_out)}", flush=True)
        with (fold_dir / "fit.log").open("w") as log:
            subprocess.run(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, check=True)
    val = last_val(head.parent / "metrics.csv")
    return {
        "fold": k,
        "held_out_categories": held_out,
        "held_out_mae_deg": val["val/held_out/elevation_mae_deg"],
        "held_out_within10_pct": val["val/held_out/elevation_within10_pct"],
        "novel_instances_mae_deg": val["val/novel_instances/elevation_mae_deg"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("name", help="the recipe's name (folders and result files)")
    parser.add_argument("--config", action="append", required=True, help="fit configs, in order")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--out", default=str(ROOT / "docs" / "results" / "elevation_cv"))
    parser.add_argument("--python", default=sys.executable)
    a = parser.parse_args(argv)
    rows = [run_fold(a.name, a.config, k, cats, a.python) for k, cats in enumerate(folds(a.folds))]
    mean = {key: round(sum(r[key] for r in rows) / len(rows), 2)
            for key in ("held_out_mae_deg", "held_out_within10_pct", "novel_instances_mae_deg")}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{a.name}.json").write_text(json.dumps(
        {"recipe": a.name, "configs": a.config, "folds": rows, "mean": mean}, indent=2) + "\n")
    lines = [f"# Elevation head `{a.name}`: categories held out, {a.folds} folds", "",
             "configs: " + " + ".join(f"`{c}`" for c in a.config), "",
             "| fold | held-out categories | held-out MAE (deg) | within 10 deg (%) | novel instances MAE |",
             "|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['fold']} | {', '.join(r['held_out_categories'])} | "
                     f"{r['held_out_mae_deg']:.2f} | {r['held_out_within10_pct']:.1f} | "
                     f"{r['novel_instances_mae_deg']:.2f} |")
    lines.append(f"| mean | | **{mean['held_out_mae_deg']:.2f}** | {mean['held_out_within10_pct']:.1f} | "
                 f"{mean['novel_instances_mae_deg']:.2f} |")
    (out / f"{a.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Cross-validation of an elevation-head recipe over the TRAINING categories.

The question for a head meant for new categories is how well it reads the elevation of a
category it never saw. The benchmark's unseen categories must not answer it (they are for the
final evaluation only), so this holds out a quarter of the 13 training categories at a time
(``data.hold_out_categories``), trains the recipe on the rest and measures the head on the
held-out categories' objects (the ``held_out`` split). The mean over the folds is the figure a
recipe is chosen by.

    python scripts/elevation/category_cv.py NAME --config configs/elevation/protocol.yaml \
        --config configs/elevation/protocol_objects500.yaml [--config OVERLAY ...]
    # a recipe trained on all 23 categories (the general head): folds over the 23
    python scripts/elevation/category_cv.py general --categories all \
        --config configs/elevation/protocol.yaml --config configs/elevation/general.yaml

Each fold runs ``python -m nope_pl fit`` in ``runs/elevation_cv/NAME/fold<k>/`` and is skipped
when its head exists, so an interrupted study resumes. Writes
``docs/results/elevation_cv/NAME.{json,md}``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from nope_pl.sweeps.category_cv import category_folds as folds
from nope_pl.sweeps.category_cv import (
    elevation_readings,
    elevation_views,
    fit_fold,
    fold_run_dir,
    fold_version_dir,
    last_val,
)

ROOT = Path(__file__).resolve().parents[2]


def run_fold(name: str, configs: list[str], k: int, held_out: list[str], py: str) -> dict:
    if not (fold_version_dir(ROOT, "elevation_cv", name, k) / "elevation_head.json").is_file():
        print(f"fold {k}: holding out {', '.join(held_out)}", flush=True)
    version = fit_fold(fold_run_dir(ROOT, "elevation_cv", name, k), configs, held_out, py, done="elevation_head.json", cwd=ROOT)
    val = last_val(version)
    return {
        "fold": k,
        "held_out_categories": held_out,
        "held_out_mae_deg": val["val/held_out/elevation_mae_deg"],
        "held_out_within10_pct": val["val/held_out/elevation_within10_pct"],
        "novel_instances_mae_deg": val["val/novel_instances/elevation_mae_deg"],
        **calibration(version, held_out),
    }


def calibration(run: Path, held_out: list[str]) -> dict[str, float]:
    """How the fold head reads the held-out categories' views (:func:`elevation_readings`)."""
    import yaml

    from nope_pl.data.datamodule import HELD_OUT
    from nope_pl.models.elevation import load_head
    from nope_pl.models.encoder import FrozenEncoder

    data = yaml.safe_load((run / "config.yaml").read_text())["data"]["init_args"]
    head, _ = load_head(run / "elevation_head", FrozenEncoder("embedded").fingerprint)
    r = elevation_readings(head, elevation_views(data, ROOT, held_out, HELD_OUT))
    return {
        "held_out_mean_std_deg": r["mean_std_deg"],
        "held_out_rms_error_over_std": r["rms_error_over_std"],
        "held_out_inside_hypotheses_pct": r["inside_hypotheses_pct"],
        "held_out_mae_recomputed_deg": r["mae_deg"],
        "held_out_mae_flipped_deg": r["mae_flipped_deg"],
        "held_out_mae_mirror_average_deg": r["mae_mirror_average_deg"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("name", help="the recipe's name (folders and result files)")
    parser.add_argument("--config", action="append", required=True, help="fit configs, in order")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--categories", choices=["protocol", "all"], default="protocol",
                        help="the categories dealt into folds: the 13 training ones (protocol) or "
                        "all 23 (a recipe trained on every category, e.g. the general head)")
    parser.add_argument("--fold-seed", type=int, default=None,
                        help="shuffle the categories with this seed before dealing them (other "
                        "folds; default: the fixed round-robin folds)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "results" / "elevation_cv"))
    parser.add_argument("--python", default=sys.executable)
    a = parser.parse_args(argv)
    rows = [run_fold(a.name, a.config, k, cats, a.python) for k, cats in enumerate(folds(a.folds, a.categories, a.fold_seed))]
    mean = {key: round(sum(r[key] for r in rows) / len(rows), 2)
            for key in ("held_out_mae_deg", "held_out_within10_pct", "novel_instances_mae_deg",
                        "held_out_mean_std_deg", "held_out_rms_error_over_std",
                        "held_out_inside_hypotheses_pct", "held_out_mae_flipped_deg",
                        "held_out_mae_mirror_average_deg")}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{a.name}.json").write_text(json.dumps(
        {"recipe": a.name, "configs": a.config, "categories": a.categories, "fold_seed": a.fold_seed, "folds": rows, "mean": mean}, indent=2) + "\n")
    lines = [f"# Elevation head `{a.name}`: categories held out, {a.folds} folds", "",
             "configs: " + " + ".join(f"`{c}`" for c in a.config), "",
             "| fold | held-out categories | held-out MAE (deg) | within 10 deg (%) | novel instances MAE "
             "| held-out mean std (deg) | RMS error / std | truth inside the 3 hypotheses (%) "
             "| held-out MAE, views flipped | held-out MAE, mean of view and flip |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows + [{"fold": "mean", "held_out_categories": [], **mean}]:
        lines.append(f"| {r['fold']} | {', '.join(r['held_out_categories'])} | "
                     f"{r['held_out_mae_deg']:.2f} | {r['held_out_within10_pct']:.1f} | "
                     f"{r['novel_instances_mae_deg']:.2f} | {r['held_out_mean_std_deg']:.1f} | "
                     f"{r['held_out_rms_error_over_std']:.2f} | {r['held_out_inside_hypotheses_pct']:.1f} | "
                     f"{r['held_out_mae_flipped_deg']:.2f} | {r['held_out_mae_mirror_average_deg']:.2f} |")
    (out / f"{a.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

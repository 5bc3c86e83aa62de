"""Cross-validation of a NOPE recipe over the TRAINING categories (held-out categories).

A scaling-study row (docs/results.md) is one training run measured on the unseen categories:
it can show a trend, but a change that would be ADOPTED (into the quickstart or
``nope_protocol``) must not be chosen by the unseen categories. This holds out a quarter of the
13 training categories at a time (``data.hold_out_categories``), trains the recipe on the rest
and reads the last validation on the held-out categories' objects (the ``held_out`` split, 50
objects per category, the validation templates of the recipe). The mean over the folds is the
figure a recipe is judged by.

    python scripts/scaling/category_cv.py objects500 --config configs/quickstart.yaml \
        --config configs/scaling/objects500.yaml
    python scripts/scaling/category_cv.py objects500+hardpairs --config configs/quickstart.yaml \
        --config configs/scaling/objects500.yaml --config configs/scaling/hardpairs.yaml
    # some folds now, the rest later:
    python scripts/scaling/category_cv.py objects500 --only 0 1 --config ...

Each fold runs ``python -m nope_pl fit`` in ``runs/unet_cv/NAME/fold<k>/``; a finished fold is
skipped and an interrupted one resumes from its ``last.ckpt``. After every fold it writes
``docs/results/unet_cv/NAME.{json,md}`` (marked incomplete until every fold is in), and a fold
recorded there is not trained again even where ``runs/`` is gone (a fresh clone): commit the
files as the folds come in and a study spans machines. A record made with other configs or
other folds is an error, not silently mixed in.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from nope_pl.atomic import atomic_write_text
from nope_pl.sweeps.category_cv import (
    category_folds,
    fit_fold,
    fold_run_dir,
    fold_version_dir,
    last_val,
    recorded_folds,
)

ROOT = Path(__file__).resolve().parents[2]
#: what each fold reports: (column title, metrics.csv key)
COLUMNS = (
    ("held-out top-1 Acc30", "val/held_out/mean/top1/acc30"),
    ("held-out top-3 Acc30", "val/held_out/mean/top3/acc30"),
    ("held-out top-1 median", "val/held_out/mean/top1/median"),
    ("held-out latent loss", "val/held_out/loss"),
    ("novel instances top-1 Acc30", "val/novel_instances/mean/top1/acc30"),
)


def run_fold(name: str, configs: list[str], k: int, held_out: list[str], py: str) -> dict:
    fold_dir = fold_run_dir(ROOT, "unet_cv", name, k)
    print(f"fold {k}: holding out {', '.join(held_out)} ({fold_dir / 'fit.log'})", flush=True)
    # the best.ckpt monitor follows the held-out split (never the unseen one); the LAST
    # validation is what is read
    version = fit_fold(fold_dir, configs, held_out, py, done="val_summary.md", cwd=ROOT,
                       extra_init_args="    monitor_split: held_out\n")
    val = last_val(version)
    missing = [key for _, key in COLUMNS if key not in val]
    if missing:
        raise SystemExit(f"{version / 'metrics.csv'}: no {', '.join(missing)} (not a NOPE run?)")
    return {"fold": k, "held_out_categories": held_out, **{key: round(val[key], 2) for _, key in COLUMNS}}


def summarise(name: str, configs: list[str], rows: list[dict], n_folds: int, out: Path) -> str:
    rows = sorted(rows, key=lambda r: r["fold"])
    complete = len(rows) == n_folds
    mean = {key: round(sum(r[key] for r in rows) / len(rows), 2) for _, key in COLUMNS}
    out.mkdir(parents=True, exist_ok=True)
    # the JSON is the study's state (a fresh clone resumes from it): written atomically
    atomic_write_text(out / f"{name}.json", json.dumps(
        {"recipe": name, "configs": configs, "complete": complete, "n_folds": n_folds,
         "folds": rows, "mean": mean if complete else None}, indent=2) + "\n")
    extent = (f"{n_folds} folds" if complete
              else f"INCOMPLETE, {len(rows)} of {n_folds} folds (no verdict until all are in)")
    lines = [f"# NOPE recipe `{name}`: training categories held out, {extent}", "",
             "configs: " + " + ".join(f"`{c}`" for c in configs), "",
             "Last validation of each fold (the recipe's validation templates); Acc in %, median in degrees.", "",
             "| fold | held-out categories | " + " | ".join(title for title, _ in COLUMNS) + " |",
             "|---|---|" + "---|" * len(COLUMNS)]
    mean_row = [{"fold": "mean" if complete else f"mean of {len(rows)}", "held_out_categories": [], **mean}]
    for r in rows + mean_row:
        lines.append(f"| {r['fold']} | {', '.join(r['held_out_categories'])} | "
                     + " | ".join(f"{r[key]:.2f}" for _, key in COLUMNS) + " |")
    text = "\n".join(lines) + "\n"
    atomic_write_text(out / f"{name}.md", text)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("name", help="the recipe's name (folders and result files)")
    parser.add_argument("--config", action="append", required=True, help="fit configs, in order")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--fold-seed", type=int, default=None,
                        help="shuffle the categories with this seed before dealing them")
    parser.add_argument("--only", type=int, nargs="+", default=None,
                        help="run these folds only (the summary waits for all of them)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "results" / "unet_cv"))
    parser.add_argument("--python", default=sys.executable)
    a = parser.parse_args(argv)
    folds = category_folds(a.folds, seed=a.fold_seed)
    bad = sorted(set(a.only or []) - set(range(len(folds))))
    if bad:
        parser.error(f"--only {bad}: folds are 0..{len(folds) - 1}")
    out = Path(a.out)
    try:
        rows = recorded_folds(out / f"{a.name}.json", a.config, folds)
    except ValueError as err:
        raise SystemExit(str(err)) from err

    def done(k: int) -> bool:
        return (fold_version_dir(ROOT, "unet_cv", a.name, k) / "val_summary.md").is_file()

    # the chosen folds run (finished ones are read from runs/); recorded ones are kept
    for k, cats in enumerate(folds):
        if k in rows and not done(k):
            print(f"fold {k}: recorded in {out / (a.name + '.json')}", flush=True)
            continue
        if a.only is None or k in a.only or done(k):
            rows[k] = run_fold(a.name, a.config, k, cats, a.python)
            summarise(a.name, a.config, list(rows.values()), len(folds), out)
    if not rows:
        return 0
    text = summarise(a.name, a.config, list(rows.values()), len(folds), out)
    if len(rows) < len(folds):
        print(f"{len(rows)} of {len(folds)} folds done; the summary is marked incomplete", flush=True)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

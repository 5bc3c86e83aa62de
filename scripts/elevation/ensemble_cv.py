"""Cross-validation of an ENSEMBLE of elevation-head recipes: their fold heads read together.

Each member recipe must have been cross-validated first by ``scripts/elevation/category_cv.py``
on the same folds (its fold heads in ``runs/elevation_cv/<member>/fold<k>/``). Per fold, the
members' heads become one :class:`~nope_pl.models.elevation.ElevationEnsemble` (their predicted
distributions averaged) and every head, each member alone and the ensemble, is read on the
same views by the same function (:func:`~nope_pl.sweeps.category_cv.elevation_readings`): the
fold's held-out categories (judged) and the novel instances (reported).

    python scripts/elevation/ensemble_cv.py NAME --member composites_steps2x \
        --member framed_steps2x --member bilateral_steps2x

Writes ``docs/results/elevation_cv/NAME.{json,md}``; trains nothing.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from nope_pl.data.datamodule import HELD_OUT
from nope_pl.models.elevation import ElevationEnsemble, load_head
from nope_pl.models.encoder import FrozenEncoder
from nope_pl.sweeps.category_cv import (
    category_folds,
    elevation_readings,
    elevation_views,
    fold_version_dir,
)

ROOT = Path(__file__).resolve().parents[2]
NOVEL = "novel_instances"


def fold_run(member: str, k: int) -> Path:
    run = fold_version_dir(ROOT, "elevation_cv", member, k)
    if not (run / "elevation_head.json").is_file():
        raise SystemExit(f"{run / 'elevation_head.json'}: missing; cross-validate the recipe "
                         f"{member!r} first (scripts/elevation/category_cv.py {member} ...)")
    return run


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("name", help="the ensemble's name (the result files)")
    parser.add_argument("--member", action="append", required=True,
                        help="a cross-validated recipe's name (runs/elevation_cv/<member>), in order")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--out", default=str(ROOT / "docs" / "results" / "elevation_cv"))
    a = parser.parse_args(argv)
    if len(a.member) < 2 or len(set(a.member)) != len(a.member):
        parser.error(f"--member {a.member}: give two or more different recipes")
    fingerprint = FrozenEncoder("embedded").fingerprint
    heads = [*a.member, "ensemble"]
    rows = []
    for k, held_out in enumerate(category_folds(a.folds)):
        runs = [fold_run(m, k) for m in a.member]
        datas = [yaml.safe_load((r / "config.yaml").read_text())["data"]["init_args"] for r in runs]
        for m, d in zip(a.member[1:], datas[1:], strict=True):
            if (d["root"], d.get("image_size", 64)) != (datas[0]["root"], datas[0].get("image_size", 64)):
                raise SystemExit(f"member {m}: render {d['root']} at {d.get('image_size', 64)} px; "
                                 f"{a.member[0]} was validated on {datas[0]['root']}: not the same views")
            if sorted(d.get("hold_out_categories", [])) != sorted(held_out):
                raise SystemExit(f"member {m}, fold {k}: held out {d.get('hold_out_categories')}, "
                                 f"the folds deal {held_out}")
        members = [load_head(r / "elevation_head", fingerprint)[0] for r in runs]
        readers = {**dict(zip(a.member, members, strict=True)), "ensemble": ElevationEnsemble(members)}
        print(f"fold {k}: {', '.join(held_out)}", flush=True)
        row = {"fold": k, "held_out_categories": held_out}
        for split in (HELD_OUT, NOVEL):
            views = elevation_views(datas[0], ROOT, held_out, split)
            row[split] = {name: elevation_readings(head, views) for name, head in readers.items()}
        rows.append(row)
        print(json.dumps(row["held_out"]["ensemble"]), flush=True)

    def mean(split: str, head: str, key: str) -> float:
        return round(sum(r[split][head][key] for r in rows) / len(rows), 2)

    keys = list(rows[0][HELD_OUT]["ensemble"])
    means = {split: {h: {key: mean(split, h, key) for key in keys} for h in heads} for split in (HELD_OUT, NOVEL)}
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{a.name}.json").write_text(json.dumps(
        {"ensemble": a.name, "members": a.member, "folds": rows, "mean": means}, indent=2) + "\n")
    lines = [f"# Elevation-head ensemble `{a.name}`: categories held out, {a.folds} folds", "",
             "members (their distributions averaged): " + ", ".join(f"`{m}`" for m in a.member), "",
             "Held-out MAE read with the view and its mirror averaged (how the shipped head is read), "
             "degrees:", "",
             "| fold | held-out categories | " + " | ".join(heads) + " |",
             "|---|---|" + "---|" * len(heads)]
    for r in rows:
        lines.append(f"| {r['fold']} | {', '.join(r['held_out_categories'])} | "
                     + " | ".join(f"{r[HELD_OUT][h]['mae_mirror_average_deg']:.2f}" for h in heads) + " |")
    lines.append("| mean | | " + " | ".join(f"{means[HELD_OUT][h]['mae_mirror_average_deg']:.2f}"
                                         for h in heads) + " |")
    lines += ["", "Means over the folds, every reading:", "",
              "| head | split | " + " | ".join(keys) + " |", "|---|---|" + "---|" * len(keys)]
    for split in (HELD_OUT, NOVEL):
        for h in heads:
            lines.append(f"| {h} | {split} | " + " | ".join(f"{means[split][h][key]}" for key in keys) + " |")
    (out / f"{a.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

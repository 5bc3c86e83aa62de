"""Nothing known against the elevation hint on categories never seen, without the unseen ones.

Issue #11's goal (nothing known >= 95 % of the hint) is measured on the benchmark's unseen
categories, which must not choose how ``pose`` reads the elevation head. Here each fold of
the cross-validation over the TRAINING categories pairs the fold's U-Net
(``scripts/scaling/category_cv.py``, ``runs/unet_cv/<unet>/fold<k>``) with the fold's
elevation head (``scripts/elevation/category_cv.py``, ``runs/elevation_cv/<head>/fold<k>``):
both trained without the fold's held-out categories, evaluated on them at 337 templates
(``held_out``: the first ``--objects`` objects of each, 5 x 5 pairs per object). Every
reading (:mod:`nope_pl.sweeps.readings`: the hint, the estimated mean, the marginal; each
without the query's elevation, with it, and with its std scaled by ``--query-std-scale``)
and the no-image baselines are scored on the same pairs.

    python scripts/elevation/settings_cv.py objects500+composites --unet objects500+composites \
        --head composites_steps2x --query-std-scale 1.93

``--benchmark`` scores instead the paper's setting (the reference pose known) without and with
the query's elevation: whether that evidence helps ``test``'s ranking on categories never seen.

Trains nothing. Writes ``docs/results/elevation_cv/settings_<name>.{json,md}`` after every
fold; a recorded fold is not evaluated again (commit the files as they come in).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from nope_pl.atomic import atomic_write_text
from nope_pl.data.datamodule import HELD_OUT, PairDataModule
from nope_pl.inference.checkpoint import load_pose_module
from nope_pl.lit.prior import PriorBaselineModule
from nope_pl.retrieval.two_way import DEFAULT_TWO_WAY
from nope_pl.sweeps.category_cv import category_folds, fold_version_dir
from nope_pl.sweeps.readings import Reading, evaluate_readings

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = ("reference_frame_hint", "reference_frame_estimated", "reference_frame_marginal")
NOTHING = ("estimated", "marginal")


def readings(scale: float, benchmark: bool = False) -> list[Reading]:
    """Every setting of SETTINGS without the query's elevation, with it and widened by
    ``scale``; with ``benchmark`` instead the known reference pose (the paper's protocol)
    without and with it."""
    if benchmark:
        return [Reading("benchmark"), Reading("benchmark", 1.0)]
    return [Reading(s, q) for s in SETTINGS for q in (None, 1.0, scale)]


def held_out_of(run: Path) -> list[str]:
    return yaml.safe_load((run / "config.yaml").read_text())["data"]["init_args"].get("hold_out_categories", [])


def evaluate_fold(k: int, held_out: list[str], a) -> dict:
    unet = fold_version_dir(ROOT, "unet_cv", a.unet, k)
    head = fold_version_dir(ROOT, "elevation_cv", a.head, k)
    ckpt, head_file = unet / "checkpoints" / "last.ckpt", head / "elevation_head.json"
    for path, how in ((unet / "val_summary.md", f"scripts/scaling/category_cv.py {a.unet}"),
                      (head_file, f"scripts/elevation/category_cv.py {a.head}")):
        if not path.is_file():
            raise SystemExit(f"{path}: missing; run the fold first ({how} ...)")
    for run in (unet, head):
        if sorted(held_out_of(run)) != sorted(held_out):
            raise SystemExit(f"{run}: held out {held_out_of(run)}, fold {k} deals {held_out}")
    model = load_pose_module(ckpt, elevation_head=str(head / "elevation_head"), test_template_level=2,
                             two_way=a.two_way, mirror_pair=a.mirror_pair)
    model.elevation_head.config.mirror_average = a.read == "view_and_mirror"  # how it is read
    data = yaml.safe_load((unet / "config.yaml").read_text())["data"]["init_args"]
    dm = PairDataModule(root=str(ROOT / data["root"]), image_size=data.get("image_size", 64),
                        serve_images=True, eval_splits=[], hold_out_categories=held_out,
                        hold_out_objects=a.objects, eval_batch_size=125)
    dm.setup("test")
    # cached latents; the flipped views a mirror-read head needs are encoded from the served
    # pixels of the held-out objects only (not the whole training render)
    dm.attach_latents(model.encoder)
    baselines = {"identity": PriorBaselineModule("identity"),
                 "random template": PriorBaselineModule("random_template")}
    print(f"fold {k}: {', '.join(held_out)} ({len(dm.eval_dataset(HELD_OUT))} pairs)", flush=True)
    results = evaluate_readings(model, dm, HELD_OUT, readings(a.query_std_scale, a.benchmark),
                                baselines, desc=f"fold {k}")
    row = {"fold": k, "held_out_categories": held_out, "pairs": len(dm.eval_dataset(HELD_OUT))}
    for name, res in results.items():
        mean = res.category_mean
        row[name] = {"top1_acc30": round(mean[1].acc_pct[30.0], 2), "top3_acc30": round(mean[3].acc_pct[30.0], 2),
                     "top5_acc30": round(mean[5].acc_pct[30.0], 2), "top1_median": round(mean[1].median_deg, 2),
                     "top1_flip150": round(mean[1].flip_pct, 2)}
    return row


def summary(rows: list[dict], a, n_folds: int) -> tuple[dict, str]:
    rows = sorted(rows, key=lambda r: r["fold"])
    names = [r.name for r in readings(a.query_std_scale, a.benchmark)] + ["identity", "random template"]
    keys = list(rows[0][names[0]])
    mean = {n: {key: round(sum(r[n][key] for r in rows) / len(rows), 2) for key in keys} for n in names}
    complete = len(rows) == n_folds
    record = {"name": a.name, "unet": a.unet, "head": a.head, "read": a.read, "objects": a.objects,
              "query_std_scale": a.query_std_scale, "benchmark": a.benchmark, "two_way": a.two_way,
              "mirror_pair": a.mirror_pair, "complete": complete, "folds": rows,
              "mean": mean if complete else None}
    extent = f"{n_folds} folds" if complete else f"INCOMPLETE, {len(rows)} of {n_folds} folds"
    fold_cols = " | ".join(f"fold {r['fold']}" for r in rows)
    title = "The query's elevation in the benchmark setting" if a.benchmark else "Nothing known vs the hint"
    lines = [f"# {title} on held-out training categories: `{a.name}`, {extent}", "",
             f"U-Net folds `runs/unet_cv/{a.unet}`, elevation-head folds `runs/elevation_cv/{a.head}` "
             f"(read: {a.read}); {a.objects} objects per held-out category, 5 x 5 pairs each, 337 "
             "templates; category mean, Acc in %, median in degrees. `+query`: the query's estimated "
             f"elevation weighs the templates (`x{a.query_std_scale:g}`: its std scaled)"
             + ("; `benchmark`: the reference pose known (the paper's protocol)." if a.benchmark else "."),
             ("Ranking: forward." if not a.two_way else f"Ranking: two-way top-{a.two_way}"
              + (" + the mirrored pair." if a.mirror_pair else ".")), "",
             f"| reading | {fold_cols} | mean top-1 Acc30 | top-3 | top-5 | top-1 median | flips (%) |",
             "|---|" + "---|" * (len(rows) + 5)]
    for n in names:
        m = mean[n]
        lines.append(f"| {n} | " + " | ".join(f"{r[n]['top1_acc30']:.2f}" for r in rows)
                     + f" | **{m['top1_acc30']:.2f}** | {m['top3_acc30']:.2f} | {m['top5_acc30']:.2f}"
                     f" | {m['top1_median']:.2f} | {m['top1_flip150']:.2f} |")
    if a.benchmark:
        return record, "\n".join(lines) + "\n"
    lines += ["", "Nothing known as a share of the hint read the same way (top-1 Acc30, mean of the folds):", ""]
    for q in ("", "+query", f"+query x{a.query_std_scale:g}"):
        hint = sum(r["hint" + q]["top1_acc30"] for r in rows) / len(rows)
        for n in NOTHING:
            got = sum(r[n + q]["top1_acc30"] for r in rows) / len(rows)
            lines.append(f"- `{n}{q}` / `hint{q}`: {got:.2f} / {hint:.2f} = {100 * got / hint:.1f} %")
    return record, "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("name", help="the study's name (its result files)")
    p.add_argument("--unet", required=True, help="a cross-validated U-Net recipe (runs/unet_cv/<unet>)")
    p.add_argument("--head", required=True, help="a cross-validated elevation-head recipe (runs/elevation_cv/<head>)")
    p.add_argument("--read", choices=("view", "view_and_mirror"), default="view_and_mirror",
                   help="how the head is read (default: the shipped protocol head's view_and_mirror)")
    p.add_argument("--objects", type=int, default=10, help="objects per held-out category (default 10)")
    p.add_argument("--query-std-scale", type=float, required=True,
                   help="the widened query evidence's std factor (fix it before the run, e.g. the "
                        "head CV's RMS error / std)")
    p.add_argument("--benchmark", action="store_true",
                   help="instead of the nothing-known readings: the benchmark setting (reference pose "
                        "known), without and with the query's elevation")
    p.add_argument("--two-way", type=int, default=DEFAULT_TWO_WAY,
                   help=f"test's two-way re-scoring of the top-K (default {DEFAULT_TWO_WAY}; 0: forward)")
    p.add_argument("--no-mirror-pair", dest="mirror_pair", action="store_false",
                   help="without the mirrored pair's reading of the two-way candidates")
    p.add_argument("--folds", type=int, default=4)
    p.add_argument("--only", type=int, nargs="+", default=None, help="evaluate only these folds now")
    p.add_argument("--out", default=str(ROOT / "docs" / "results" / "elevation_cv"))
    a = p.parse_args(argv)
    if a.objects < 1:
        p.error(f"--objects {a.objects}: at least 1")
    if not a.query_std_scale > 0:
        p.error(f"--query-std-scale {a.query_std_scale}: must be positive")
    out = Path(a.out)
    path = out / f"settings_{a.name}.json"
    options = {"unet": a.unet, "head": a.head, "read": a.read, "objects": a.objects,
               "query_std_scale": a.query_std_scale, "benchmark": a.benchmark, "two_way": a.two_way,
               "mirror_pair": a.mirror_pair}
    # the options records older than them lack (their ranking was not recorded: not resumable)
    recorded_before = {"benchmark": False}
    rows: dict[int, dict] = {}
    if path.is_file():
        record = json.loads(path.read_text())
        recorded = {key: record.get(key, recorded_before.get(key)) for key in options}
        if recorded != options:
            raise SystemExit(f"{path}: recorded with {recorded}, not {options}; use another name")
        rows = {int(r["fold"]): r for r in record["folds"]}
    folds = category_folds(a.folds)
    for k, held_out in enumerate(folds):
        if k in rows or (a.only is not None and k not in a.only):
            continue
        rows[k] = evaluate_fold(k, held_out, a)
        record, md = summary(list(rows.values()), a, len(folds))
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(record, indent=2) + "\n")
        atomic_write_text(path.with_suffix(".md"), md)
        print(md, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

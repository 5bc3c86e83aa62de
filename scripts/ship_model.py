"""Ship a trained checkpoint as a named model inside the package (nope_pl/assets/models/NAME).

    .venv/bin/python scripts/ship_model.py nope_protocol runs/.../last.ckpt \
        --recipe "bash scripts/scaling/run_row.sh objects500+composites+steps2.6x" \
        --config configs/quickstart.yaml --config configs/scaling/objects500.yaml ...

1. float16 weights + metadata + the evaluation config (nope_pl.inference.shipped);
2. Table 1 of the SHIPPED float16 weights with ``python -m nope_pl test --ckpt_path NAME``
   (the command users run), written beside the weights as table1.md and summarised in
   model.json;
3. the pinned subset (one unseen object per category) that tests/inference/test_shipped.py
   reproduces, recorded in model.json.

``--refigure`` keeps the shipped weights and metadata and redoes 2-3 only, with the evaluation
config written anew from this script's template: what an evaluation change (e.g. a new default
ranking) needs, without the training run the weights came from.

    .venv/bin/python scripts/ship_model.py nope_protocol --refigure
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nope_pl.atomic import atomic_write_json, atomic_write_text  # noqa: E402
from nope_pl.inference import shipped  # noqa: E402

EVAL_YAML = """\
# Evaluation config of the shipped model {name}: `python -m nope_pl test --ckpt_path {name}`
# uses it when no --config is given. It renders the embedded benchmark's evaluation splits
# (the same objects as every table in docs/results.md) into {root} if they are missing, and
# prints Table 1 at 337 templates (benchmark setting). Pass --config to use other data.
seed_everything: 0
trainer:
  accelerator: auto
  devices: 1
  default_root_dir: runs/shipped/{name}
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {{save_dir: runs/shipped/{name}, name: test}}
  callbacks:
    - class_path: nope_pl.lit.callbacks.LogProgress
    - class_path: nope_pl.lit.callbacks.ResultsWriter
model:
  class_path: nope_pl.lit.nope.NopeModule
  init_args:
    test_template_level: 2
    test_settings: [benchmark]
    chunk_size: 256
data:
  class_path: nope_pl.data.datamodule.PairDataModule
  init_args:
    root: {root}
    render:
      objects_per_category: {{novel_instances: 4, unseen: 5}}
      image_size: 64
      seed: 0
      workers: 2
    image_size: 64
    eval_batch_size: 125
    serve_images: false
"""


def summary(results: dict) -> dict:
    """The figures a reader compares: category means of the benchmark setting."""
    bench = results["settings"]["benchmark"]
    unseen, novel = bench["unseen"]["mean"], bench["novel_instances"]["mean"]
    return {
        "unseen_top1_acc30": unseen["top1"]["acc30"],
        "unseen_top3_acc30": unseen["top3"]["acc30"],
        "unseen_top5_acc30": unseen["top5"]["acc30"],
        "unseen_top1_median_deg": unseen["top1"]["median_deg"],
        "unseen_top1_flip150": unseen["top1"].get("flip150"),
        "novel_top1_acc30": novel["top1"]["acc30"],
        "templates": 337,
        "setting": "benchmark",
    }


def measure(name: str, eval_root: str) -> dict:
    """Table 1 of the shipped weights by the users' command, and the pinned subset, written
    beside them (``table1.md``, ``model.json`` figures)."""
    subprocess.run([sys.executable, "-m", "nope_pl", "test", "--ckpt_path", name], check=True, cwd=ROOT)
    runs = sorted((ROOT / "runs" / "shipped" / name / "test").glob("version_*"),
                  key=lambda p: p.stat().st_mtime)
    results = json.loads((runs[-1] / "results.json").read_text())
    table = (runs[-1] / "results.md").read_text()

    from nope_pl.inference.shipped import pinned_subset_figures

    with tempfile.TemporaryDirectory() as tmp:
        pinned = pinned_subset_figures(name, Path(tmp) / "subset")
    meta_path = shipped.shipped_dir(name) / "model.json"
    meta = json.loads(meta_path.read_text())
    meta["figures"] = {"table1": summary(results), "pinned_subset": pinned}
    atomic_write_json(meta_path, meta)
    atomic_write_text(
        meta_path.with_name("table1.md"),
        f"# {name}: Table 1 of the shipped float16 weights\n\n"
        f"`python -m nope_pl test --ckpt_path {name}` ({eval_root}, 337 templates).\n\n" + table,
    )
    return meta["figures"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name")
    ap.add_argument("checkpoint", type=Path, nargs="?", help="the run's checkpoint (not with --refigure)")
    ap.add_argument("--refigure", action="store_true",
                    help="keep the shipped weights; re-measure Table 1 and the pinned subset only")
    ap.add_argument("--recipe", help="the command that trains it")
    ap.add_argument("--config", action="append", default=[], help="its config files, in order")
    ap.add_argument("--notes", default="", help="what a user should know about it")
    ap.add_argument("--eval-root", default="data/quickstart")
    ap.add_argument("--elevation-head", default=None,
                    help="the shipped elevation head the model is paired with (pose uses it)")
    args = ap.parse_args()

    eval_yaml = EVAL_YAML.format(name=args.name, root=args.eval_root)
    if args.refigure:
        if args.checkpoint is not None or args.recipe or args.config or args.elevation_head:
            ap.error("--refigure keeps the shipped weights and metadata: no checkpoint, --recipe, "
                     "--config or --elevation-head")
        if not shipped.is_shipped(args.name):
            ap.error(f"--refigure: {args.name} is not a shipped model ({', '.join(shipped.shipped_names())})")
        atomic_write_text(shipped.shipped_dir(args.name) / "eval.yaml", eval_yaml)
    else:
        if args.checkpoint is None or not args.recipe:
            ap.error("a checkpoint and --recipe are needed to ship a model (or --refigure)")
        recipe = {"command": args.recipe, "configs": args.config, "notes": args.notes}
        out = shipped.export_shipped_model(args.checkpoint, args.name, recipe, eval_yaml,
                                           hyper_parameter_overrides=(
                                               {"elevation_head": args.elevation_head}
                                               if args.elevation_head else None))
        print(f"exported {out} ({(out / 'weights.safetensors').stat().st_size / 1e6:.2f} MB)")
    print(json.dumps(measure(args.name, args.eval_root), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Cross-validation over held-out TRAINING categories: how a recipe does on categories it never saw.

The benchmark's unseen categories are for the final evaluation only, so a recipe meant for new
categories is chosen without them: a quarter of the 13 training categories at a time leaves
training (``data.hold_out_categories``) and is evaluated as the ``held_out`` split, and the mean
over the folds is the figure a recipe is judged by. The study scripts
(``scripts/elevation/category_cv.py`` for elevation heads, ``scripts/scaling/category_cv.py`` for
NOPE U-Nets) run one ``python -m nope_pl fit`` per fold through :func:`fit_fold`; a fold whose
run has finished is skipped and an interrupted one resumes from its ``last.ckpt``.
"""

from __future__ import annotations

import json
import math
import random
import subprocess
from pathlib import Path

from nope_pl.atomic import atomic_write_text
from nope_pl.lit.resume import read_metrics_history
from nope_pl.render import TRAIN_CATEGORIES, UNSEEN_CATEGORIES

__all__ = ["category_folds", "fit_fold", "last_val", "recorded_folds"]


def category_folds(n: int, categories: str = "protocol", seed: int | None = None) -> list[list[str]]:
    """The training categories dealt round-robin into ``n`` folds (fixed, not tuned):
    ``protocol`` the paper's 13, ``all`` the 23 of a recipe trained on every category
    (``configs/elevation/general.yaml``: the unseen categories' TRAINING instances). With
    ``seed`` the categories are shuffled by it first: other folds, to confirm a result on
    groupings not looked at before."""
    if categories not in ("protocol", "all"):
        raise ValueError(f"categories {categories!r}: 'protocol' or 'all'")
    if not 2 <= n <= len(TRAIN_CATEGORIES):
        raise ValueError(f"folds {n}: between 2 and {len(TRAIN_CATEGORIES)}")
    cats = list(TRAIN_CATEGORIES) + (list(UNSEEN_CATEGORIES) if categories == "all" else [])
    if seed is not None:
        random.Random(seed).shuffle(cats)
    return [cats[k::n] for k in range(n)]


def last_val(version_dir: Path) -> dict[str, float]:
    """The last logged value of every validation column of a run's ``metrics.csv``."""
    out: dict[str, float] = {}
    for row in read_metrics_history(version_dir, before_step=math.inf):
        out.update({key: value for key, value in row.items() if key.startswith("val/")})
    return out


def fit_fold(fold_dir: Path, configs: list[str], held_out: list[str], python: str, done: str,
             cwd: Path, extra_init_args: str = "") -> Path:
    """Train one fold (unless ``<version dir>/<done>`` exists) and return its version dir.

    The fold's overlay (``fold_dir/overlay.yaml``, composed after ``configs``) logs to
    ``fold_dir/cv/version_0``, evaluates ``novel_instances`` (the benchmark's unseen split stays
    out) plus the ``held_out`` split, and holds out ``held_out``; ``extra_init_args`` are more
    lines for the model's ``init_args`` (indented by four spaces). The run's output goes to
    ``fold_dir/fit.log``; a failed run raises ``CalledProcessError`` naming that log.
    """
    fold_dir = Path(fold_dir)
    version = fold_dir / "cv" / "version_0"
    if (version / done).is_file():
        return version
    fold_dir.mkdir(parents=True, exist_ok=True)
    overlay = fold_dir / "overlay.yaml"
    model = f"model:\n  init_args:\n{extra_init_args}" if extra_init_args else ""
    atomic_write_text(overlay,
        "trainer:\n"
        f"  default_root_dir: {fold_dir}\n"
        "  logger:\n"
        "    - class_path: lightning.pytorch.loggers.CSVLogger\n"
        f"      init_args: {{save_dir: {fold_dir}, name: cv, version: 0}}\n"
        "data:\n"
        "  init_args:\n"
        "    eval_splits: [novel_instances]\n"
        f"    hold_out_categories: {json.dumps(held_out)}\n"
        + model
    )
    cmd = [python, "-m", "nope_pl", "fit", *sum((["--config", c] for c in configs), []),
           "--config", str(overlay)]
    if (version / "checkpoints" / "last.ckpt").is_file():
        cmd += ["--ckpt_path", "last"]  # an interrupted fold goes on where it stopped
    with (fold_dir / "fit.log").open("a") as log:
        result = subprocess.run(cmd, cwd=cwd, stdout=log, stderr=subprocess.STDOUT)
    if result.returncode != 0 or not (version / done).is_file():
        raise subprocess.CalledProcessError(result.returncode, cmd,
                                            output=f"fold failed: see {fold_dir / 'fit.log'}")
    return version


def recorded_folds(path: Path, configs: list[str], folds: list[list[str]]) -> dict[int, dict]:
    """The folds a study has already recorded in ``path`` (its results JSON, committed as the
    folds come in), by fold index, so that a fresh clone does not train them again. A record
    made with other ``configs``, or whose fold held out other categories than ``folds`` (other
    fold count or seed), is an error: mixing it in would compare different studies."""
    if not path.is_file():
        return {}
    try:
        record = json.loads(path.read_text())
        rows = {int(r["fold"]): r for r in record["folds"]}
        recorded_configs = record["configs"]
    except (ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{path}: not a cross-validation record ({err!r}); move it away") from err
    if recorded_configs != configs:
        raise ValueError(f"{path}: recorded with configs {recorded_configs}, not {configs}; "
                         "use another name or move the record away")
    for k, r in rows.items():
        if k >= len(folds) or r.get("held_out_categories") != folds[k]:
            raise ValueError(f"{path}: fold {k} held out {r.get('held_out_categories')}, this "
                             f"study's fold {k} holds out {folds[k] if k < len(folds) else 'nothing'} "
                             "(other --folds or --fold-seed?)")
    return rows

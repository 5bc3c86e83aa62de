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
import random
import subprocess
from dataclasses import dataclass
from pathlib import Path

import torch

from nope_pl.atomic import atomic_write_text
from nope_pl.lit.resume import read_metrics_history
from nope_pl.render import TRAIN_CATEGORIES, UNSEEN_CATEGORIES

__all__ = ["ElevationViews", "category_folds", "elevation_readings", "elevation_views", "fit_fold",
           "fold_run_dir", "fold_version_dir", "last_val", "recorded_folds"]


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
    for row in read_metrics_history(version_dir):
        out.update({key: value for key, value in row.items() if key.startswith("val/")})
    return out


def fold_run_dir(root: Path, study: str, name: str, k: int) -> Path:
    """Where fold ``k`` of recipe ``name`` runs: ``<root>/runs/<study>/<name>/fold<k>``
    (``study``: ``unet_cv`` for the U-Net, ``elevation_cv`` for the elevation heads)."""
    return Path(root) / "runs" / study / name / f"fold{k}"


def fold_version_dir(root: Path, study: str, name: str, k: int) -> Path:
    """The fold's run (its checkpoints, ``config.yaml``, ``metrics.csv``), as :func:`fit_fold`
    logs it."""
    return _version(fold_run_dir(root, study, name, k))


def _version(fold: Path) -> Path:
    return Path(fold) / "cv" / "version_0"  # the logger of fit_fold's overlay: name cv, version 0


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
    version = _version(fold_dir)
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


@dataclass
class ElevationViews:
    """Every view of a split's objects, once: its latent, its flipped view's latent, the truth."""

    latents: torch.Tensor  # (N, c, h, w)
    mirror_latents: torch.Tensor  # (N, c, h, w) the views flipped left-right, encoded
    elevation_deg: torch.Tensor  # (N,) the cameras' true elevation


def elevation_views(data: dict, root: Path, held_out: list[str], split: str,
                    hold_out_objects: int | None = None) -> ElevationViews:
    """The views an elevation head is read on in a fold: ``split`` is ``held_out`` (the fold's
    held-out categories, from the training render; ``hold_out_objects`` per category, default
    the DataModule's) or an evaluation split (``novel_instances``). ``data`` is the fold run's
    ``data.init_args`` (its render root and image size)."""
    from nope_pl.data.datamodule import HELD_OUT, PairDataModule
    from nope_pl.data.dataset import VIEWS_PER_KIND, load_rgba, rgba_to_tensors, view_image_path
    from nope_pl.lit.elevation import elevation_deg
    from nope_pl.models.encoder import FrozenEncoder

    size = data.get("image_size", 64)
    dm = PairDataModule(root=str(root / data["root"]), image_size=size, serve_images=False,
                        eval_splits=[] if split == HELD_OUT else [split], hold_out_categories=held_out,
                        **({} if hold_out_objects is None else {"hold_out_objects": hold_out_objects}))
    dm.setup("validate")
    encoder = FrozenEncoder("embedded")
    dm.attach_latents(encoder)
    objects = dm.eval_dataset(split).objects
    name = dm.train_split if split == HELD_OUT else split
    index = dm.splits[name]
    images = torch.stack([
        rgba_to_tensors(load_rgba(view_image_path(index.root, index.records[int(o)].idx, v), size))[0]
        for o in objects for v in range(2 * VIEWS_PER_KIND)])
    with torch.no_grad():
        mirror = torch.cat([encoder.encode(c.flip(-1)) for c in images.split(256)])
    return ElevationViews(
        latents=dm.latents[name][objects].flatten(0, 1).float(),
        mirror_latents=mirror.float(),
        elevation_deg=elevation_deg(index.T_cam_obj[objects][:, :, :3, :3].reshape(-1, 3, 3).float()),
    )


def elevation_readings(head, views: ElevationViews) -> dict[str, float]:
    """How an elevation head (or ensemble) reads ``views``: its error read from the view alone,
    from the flipped view, and from both averaged (how a ``mirror_average`` head is read), and
    how far its stated uncertainty is from that error: the RMS of error / std of the view
    reading, and the share of views whose true elevation lies inside the span of ``pose``'s
    three marginal hypotheses (mean -/+ sqrt(3) std)."""
    with torch.no_grad():
        head = head.eval()
        prob, prob_mirror = head.probabilities(views.latents), head.probabilities(views.mirror_latents)
        est = head.estimate_from_prob(prob)
        est_mirror = head.estimate_from_prob(prob_mirror)
        est_both = head.estimate_from_prob((prob + prob_mirror) / 2)
    truth = views.elevation_deg
    err = est.elevation_deg - truth
    z = err / est.std_deg.clamp_min(1e-3)
    err_both = est_both.elevation_deg - truth
    z_both = err_both / est_both.std_deg.clamp_min(1e-3)
    return {
        "mean_std_deg": round(float(est.std_deg.mean()), 2),
        "rms_error_over_std": round(float(z.pow(2).mean().sqrt()), 2),
        "inside_hypotheses_pct": round(float(100 * (z.abs() <= 3 ** 0.5).float().mean()), 1),
        "mae_deg": round(float(err.abs().mean()), 2),
        "within10_pct": round(float(100 * (err.abs() <= 10).float().mean()), 1),
        "mae_flipped_deg": round(float((est_mirror.elevation_deg - truth).abs().mean()), 2),
        "mae_mirror_average_deg": round(float(err_both.abs().mean()), 2),
        "mirror_average_rms_error_over_std": round(float(z_both.pow(2).mean().sqrt()), 2),
        "mirror_average_inside_hypotheses_pct": round(float(100 * (z_both.abs() <= 3 ** 0.5).float().mean()), 1),
    }

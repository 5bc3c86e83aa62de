"""Write the benchmark dataset to disk (layout of ``docs/dataset_format.md``).

Data flow: a *plan* (pure function of the arguments: which objects, with which seeds, at which
index) -> per object, in a worker process with its own GL context: build the mesh, sample
5 reference + 5 query cameras on the upper hemisphere and a light, render, check the views,
write the object's folder atomically -> per split, the metadata list.

Guarantees:

- Deterministic: an object's images depend only on (seed, split, category, instance index,
  image size), not on the number of workers or on interruptions.
- Resumable: each object is written to a temporary folder and renamed into place, so an
  existing ``images/{idx:06d}/`` is complete; re-running skips those. ``metaData_shapeNet.json``
  is written (atomically) only once every object of the split exists.
- Extensible: objects are interleaved across categories (idx = instance * n_categories +
  category), so raising ``objects_per_category`` appends objects without moving the old ones.
- Checked: a view whose object mask is (nearly) empty or touches the image border fails the
  object with :class:`ObjectRenderError`; nothing is written for it and the run ends with a
  :class:`DatasetRenderError` naming every failed object.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import shutil
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from nope_pl.atomic import atomic_write_text
from nope_pl.data.format import (  # noqa: F401  (re-exported by nope_pl.render)
    MANIFEST_NAME,
    METADATA_NAME,
    POSES_NAME,
    RECORD_NAME,
    RENDER_IMAGE_SIZE,
    VIEWS_PER_KIND,
    view_file_name,
)
from nope_pl.geometry import Symmetry, sample_upper_hemisphere_poses
from nope_pl.render.procedural.categories import TRAIN_CATEGORIES, UNSEEN_CATEGORIES
from nope_pl.render.procedural.composite import COMPOSITE_FAMILIES
from nope_pl.render.renderer import (
    Renderer,
    default_camera_distance,
    default_intrinsics,
    gl_was_used,
    sample_light,
)
from nope_pl.render.sources import (
    ObjectSource,
    build_mesh,
    collect_sources,
    is_unseen_category,
    synset_of,
)

__all__ = [
    "SPLITS",
    "METADATA_NAME",
    "NUM_REF_VIEWS",
    "NUM_QUERY_VIEWS",
    "GENERATOR_VERSION",
    "ObjectSpec",
    "ObjectRenderError",
    "DatasetRenderError",
    "plan_split",
    "render_object",
    "render_dataset",
    "split_is_complete",
]

SPLITS = ("train", "novel_instances", "unseen")
NUM_REF_VIEWS = VIEWS_PER_KIND  # the layout (nope_pl.data.format) fixes both
NUM_QUERY_VIEWS = VIEWS_PER_KIND
#: Bumped whenever generators or rendering change what a seed produces.
GENERATOR_VERSION = 1
#: Seconds to wait for the next finished object before declaring a worker stuck (time the
#: render was stopped, e.g. ``kill -STOP`` or a suspended machine, does not count).
TASK_TIMEOUT_S = 600
#: The watchdog's polling slice, seconds.
_POLL_S = 5.0
#: A view fails when the object covers less than this fraction of the image.
MIN_MASK_FRACTION = 0.002

_SPLIT_CODES = {"train": 0, "novel_instances": 1, "unseen": 2}


class ObjectRenderError(RuntimeError):
    """One object rendered empty or out of frame."""


class DatasetRenderError(RuntimeError):
    """Some objects of a run failed; the others were written."""


@dataclass(frozen=True)
class ObjectSpec:
    """Everything needed to render one object, independent of any other."""

    split: str
    idx: int  # index in the split's metadata list and folder name
    category_name: str
    obj_id: str
    mesh_source: dict
    view_seed: int  # cameras and light
    symmetry: dict | None = None  # None: the mesh source knows it


def _mix(*values: int) -> int:
    """A stable 31-bit integer from integers (SeedSequence hashing, not Python's hash)."""
    return int(np.random.SeedSequence([int(v) for v in values]).generate_state(1)[0] >> 1)


def _category_code(name: str) -> int:
    return int.from_bytes(name.encode()[:8].ljust(8, b"\0"), "little") % (2**31)


def _split_categories(split: str, available: Iterable[str] | None = None) -> list[str]:
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    if available is None:
        return list(UNSEEN_CATEGORIES if split == "unseen" else TRAIN_CATEGORIES)
    available = list(available)
    if split == "unseen":
        return [c for c in available if is_unseen_category(c)]
    return [c for c in TRAIN_CATEGORIES if c in available]


#: ``train_categories="all"``: instance ``i`` of an unseen category in ``train`` is drawn as
#: instance ``i + GENERAL_TRAIN_OFFSET``, so a general model's training objects never repeat the
#: first million ``unseen`` evaluation objects of the same seed.
GENERAL_TRAIN_OFFSET = 1_000_000
TRAIN_CATEGORY_CHOICES = ("protocol", "all")

#: File sources: this share of a category's (shuffled) models is held out for novel_instances.
NOVEL_HOLDOUT_FRACTION = 0.1


def _check_variant_symmetry(category: str, symmetry: Symmetry | None) -> None:
    """Mesh variants keep a symmetry about the up axis (z) only; refuse one they would break."""
    if symmetry is None or symmetry.kind == "none":
        return
    axis = np.asarray(symmetry.axis, dtype=float)
    if abs(abs(axis[2]) - np.linalg.norm(axis)) > 1e-6:
        raise ValueError(f"{category}: symmetry axis {list(axis)} is not the up axis; mesh variants "
                         f"(train_categories='all' with few models) would break it")


def plan_split(
    split: str,
    objects_per_category: int,
    seed: int = 0,
    sources: Mapping[str, list[ObjectSource]] | None = None,
    categories: list[str] | None = None,
    train_categories: str = "protocol",
) -> list[ObjectSpec]:
    """The objects of one split, in metadata order (instance-major, category-minor).

    ``train_categories="all"`` (procedural only) trains on the unseen categories too, for a
    model meant for users rather than for the paper's protocol: their training instances are
    drawn from :data:`GENERAL_TRAIN_OFFSET` on, disjoint from the ``unseen`` split's objects.

    Procedural (``sources=None``): instance i of a category gets seed ``base + 2 i`` in
    ``train``/``unseen`` and ``base + 2 i + 1`` in ``novel_instances``, so held-out instances
    never repeat training ones. File sources: a category's models are shuffled once by
    ``seed``; the last :data:`NOVEL_HOLDOUT_FRACTION` of them are held out for
    ``novel_instances``, ``train`` draws from the others, ``unseen`` from all. With
    ``train_categories="all"`` a file source's ``train`` split takes every category folder
    (not only the paper's training categories' names), and a category with fewer models than
    requested repeats them as variants (:func:`~nope_pl.render.sources.mesh_variant`: other
    proportions and colour, ``mesh_source["variant"]``), so a few real meshes make a training set.
    """
    if train_categories not in TRAIN_CATEGORY_CHOICES:
        raise ValueError(f"train_categories must be one of {TRAIN_CATEGORY_CHOICES}, got {train_categories!r}")
    general = split == "train" and train_categories == "all"
    if general and sources is not None:
        cats = list(sources.keys())  # every category folder trains
    else:
        cats = _split_categories(split, None if sources is None else sources.keys())
        if general:
            cats = cats + list(UNSEEN_CATEGORIES)
    if categories is not None:
        cats = [c for c in cats if c in categories]
    rows: list[tuple[int, int, str, str, dict, dict | None, int]] = []
    for c_idx, name in enumerate(cats):
        if sources is None:
            base = _mix(seed, _category_code(name)) & ~1
            offset = 1 if split == "novel_instances" else 0
            first = GENERAL_TRAIN_OFFSET if general and name in UNSEEN_CATEGORIES else 0
            for i in range(objects_per_category):
                obj_seed = (base + 2 * (first + i) + offset) % (2**31)
                mesh_source = {"kind": "procedural", "category_name": name, "seed": obj_seed}
                rows.append((i, c_idx, name, f"{name}_{obj_seed}", mesh_source, None, first + i))
            continue
        pool = list(sources[name])
        order = np.random.default_rng(_mix(seed, _category_code(name))).permutation(len(pool))
        pool = [pool[k] for k in order]
        if split != "unseen":
            n_novel = max(1, round(NOVEL_HOLDOUT_FRACTION * len(pool))) if len(pool) > 1 else 0
            pool = (
                pool[len(pool) - n_novel :]
                if split == "novel_instances"
                else pool[: len(pool) - n_novel]
            )
        if general and pool:
            picks = [(pool[i % len(pool)], i // len(pool)) for i in range(objects_per_category)]
        else:
            if len(pool) < objects_per_category:
                print(
                    f"warning: {name}: {len(pool)} models available for {split}, "
                    f"{objects_per_category} requested",
                    file=sys.stderr,
                )
            picks = [(src, 0) for src in pool[:objects_per_category]]
        for i, (src, variant) in enumerate(picks):
            symmetry = src.symmetry.to_dict() if src.symmetry is not None else None
            obj_id, mesh_source = src.obj_id, src.mesh_source
            if variant:
                _check_variant_symmetry(name, src.symmetry)
                obj_id, mesh_source = f"{obj_id}_v{variant}", {**mesh_source, "variant": variant}
            rows.append((i, c_idx, name, obj_id, mesh_source, symmetry, i))
    rows.sort(key=lambda r: (r[0], r[1]))
    return [
        ObjectSpec(
            split=split,
            idx=k,
            category_name=name,
            obj_id=obj_id,
            mesh_source=mesh_source,
            view_seed=_mix(seed, _SPLIT_CODES[split], _category_code(name), instance, 7),
            symmetry=symmetry,
        )
        for k, (_, _, name, obj_id, mesh_source, symmetry, instance) in enumerate(rows)
    ]


# --------------------------------------------------------------------------- one object
def _diameter(vertices: np.ndarray) -> float:
    """Largest distance between two vertices (over the convex hull's vertices)."""
    from scipy.spatial import ConvexHull

    try:
        v = vertices[ConvexHull(vertices).vertices]
    except Exception:  # flat or degenerate point sets
        v = vertices
    if len(v) > 3000:
        v = v[np.linspace(0, len(v) - 1, 3000).astype(int)]
    d2 = ((v[:, None, :] - v[None, :, :]) ** 2).sum(-1)
    return float(np.sqrt(d2.max()))


def sample_views(view_seed: int, n: int = NUM_REF_VIEWS + NUM_QUERY_VIEWS) -> torch.Tensor:
    """(n, 4, 4) float64 benchmark cameras of an object (first refs, then queries)."""
    g = torch.Generator().manual_seed(int(view_seed))
    return sample_upper_hemisphere_poses(n, default_camera_distance(), generator=g)


def check_views(mask: np.ndarray, obj_id: str) -> None:
    """Raise :class:`ObjectRenderError` if a view (N, H, W) is empty or touches the border."""
    H, W = mask.shape[1:]
    for v, m in enumerate(mask):
        if m.sum() < MIN_MASK_FRACTION * H * W:
            raise ObjectRenderError(f"{obj_id}: view {v} is empty ({int(m.sum())} object pixels)")
        if m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any():
            raise ObjectRenderError(f"{obj_id}: view {v} touches the image border (out of frame)")


def render_object(spec: ObjectSpec, renderer: Renderer) -> tuple[dict, np.ndarray, np.ndarray]:
    """Render one object: (record, rgba (10, H, W, 4) uint8, T_cam_obj (10, 4, 4) float32)."""
    mesh, known_symmetry = build_mesh(spec.mesh_source)
    if spec.symmetry is not None:
        symmetry = Symmetry.from_dict(spec.symmetry)
    else:
        symmetry = known_symmetry or Symmetry()
    T = sample_views(spec.view_seed)
    light = sample_light(np.random.default_rng(spec.view_seed))
    K = default_intrinsics((renderer.width, renderer.height))
    out = renderer.render(mesh, T, K, light=light, compute_depth=False)
    check_views(out.mask, spec.obj_id)
    record = {
        "category": synset_of(spec.category_name),
        "category_name": spec.category_name,
        "obj_id": spec.obj_id,
        "diameter": _diameter(np.asarray(mesh.vertices)),
        "symmetry": symmetry.to_dict(),
        "mesh_source": spec.mesh_source,
    }
    return record, out.rgba, T.numpy().astype(np.float32)


def _write_png(tmp_file: Path, rgba: np.ndarray) -> None:
    """One view into the temporary object folder of :func:`write_object`."""
    bgra = cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGRA)
    if not cv2.imwrite(str(tmp_file), bgra, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
        raise OSError(f"could not write {tmp_file}")


def write_object(split_dir: Path, spec: ObjectSpec, renderer: Renderer) -> dict:
    """Render and write ``images/{idx:06d}/`` atomically (temporary folder, then rename)."""
    images = split_dir / "images"
    final = images / f"{spec.idx:06d}"
    tmp = images / f".tmp-{spec.idx:06d}-{os.getpid()}"
    record, rgba, T = render_object(spec, renderer)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    for v in range(NUM_REF_VIEWS + NUM_QUERY_VIEWS):
        _write_png(tmp / view_file_name(v), rgba[v])
    K = default_intrinsics((renderer.width, renderer.height)).numpy().astype(np.float32)
    np.savez(tmp / POSES_NAME, ref=T[:NUM_REF_VIEWS], query=T[NUM_REF_VIEWS:], K=K)
    (tmp / RECORD_NAME).write_text(json.dumps(record, indent=1))
    os.replace(tmp, final)  # atomic: a visible object folder is always complete
    return record


# ------------------------------------------------------------------------------ workers
_WORKER: dict = {}


def _worker_init(image_size: int, supersample: int) -> None:
    # the GL context is created lazily inside the worker process (never before a fork);
    # one thread each for torch and OpenCV: the parallelism is the worker processes
    _WORKER["renderer"] = Renderer(image_size, supersample=supersample)
    torch.set_num_threads(1)
    cv2.setNumThreads(1)


def _start_method() -> str:
    """``fork`` where it is safe (Linux, GL never used in this process), else ``spawn``.

    ``fork`` also works from scripts without an ``if __name__ == "__main__"`` guard, which
    ``spawn`` needs; but a process that has ever created a GL context must not be forked
    (Mesa's driver threads and locks do not survive it: the children hang).
    """
    if sys.platform == "linux" and "fork" in mp.get_all_start_methods() and not gl_was_used():
        return "fork"
    return "spawn"


def _worker_chunk(tasks: list[tuple[str, ObjectSpec]]) -> list[tuple[ObjectSpec, str | None]]:
    return [_worker_task(t) for t in tasks]


def _worker_task(args: tuple[str, ObjectSpec]) -> tuple[ObjectSpec, str | None]:
    split_dir, spec = args
    try:
        write_object(Path(split_dir), spec, _WORKER["renderer"])
        return spec, None
    except ObjectRenderError as e:
        return spec, str(e)
    except Exception as e:  # a broken mesh file must not take the whole run down
        return spec, f"{spec.obj_id}: {type(e).__name__}: {e}"


# ------------------------------------------------------------------------------ dataset
def _manifest(
    image_size: int,
    seed: int,
    source: str,
    source_root: str | None,
    supersample: int,
    categories: list[str] | None,
    train_categories: str = "protocol",
) -> dict:
    """Settings that decide what a folder holds; a resumed run must match them."""
    general = {"train_categories": train_categories} if train_categories != "protocol" else {}
    return {
        **general,
        "generator_version": GENERATOR_VERSION,
        "image_size": image_size,
        "seed": seed,
        "source": source,
        "source_root": source_root,
        "supersample": supersample,
        "categories": None if categories is None else sorted(categories),
        "camera_distance": default_camera_distance(),
        "num_ref_views": NUM_REF_VIEWS,
        "num_query_views": NUM_QUERY_VIEWS,
    }


def _check_manifest(out_dir: Path, manifest: dict, overwrite: bool) -> None:
    path = out_dir / MANIFEST_NAME
    if path.exists() and not overwrite:
        existing = json.loads(path.read_text())
        if existing != manifest:
            diff = {k: (existing.get(k), v) for k, v in manifest.items() if existing.get(k) != v}
            raise ValueError(
                f"{out_dir} holds a dataset rendered with other settings {diff} "
                "(existing, requested); use another --out or --overwrite"
            )
    out_dir.mkdir(parents=True, exist_ok=True)
    _atomic_write_json(path, manifest)


def _atomic_write_json(path: Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=1))


def split_is_complete(split_dir: Path, plan: list[ObjectSpec]) -> bool:
    """Metadata present and listing exactly the planned objects, every folder present."""
    meta = split_dir / METADATA_NAME
    if not meta.exists():
        return False
    try:
        records = json.loads(meta.read_text())
    except json.JSONDecodeError:
        return False
    if [r.get("obj_id") for r in records] != [s.obj_id for s in plan]:
        return False
    return all((split_dir / "images" / f"{s.idx:06d}").is_dir() for s in plan)


def _normalise_counts(objects_per_category, splits) -> dict[str, int]:
    if isinstance(objects_per_category, int):
        counts = {s: objects_per_category for s in splits}
    else:
        counts = {s: int(objects_per_category[s]) for s in splits if s in objects_per_category}
    for s in counts:
        if s not in SPLITS:
            raise ValueError(f"unknown split {s!r}; expected one of {SPLITS}")
    return counts


def render_dataset(
    out_dir: str | Path,
    objects_per_category: int | Mapping[str, int],
    image_size: int = RENDER_IMAGE_SIZE,
    seed: int = 0,
    workers: int = 2,
    splits: Iterable[str] | None = None,
    source: str = "procedural",
    source_root: str | Path | None = None,
    categories: list[str] | None = None,
    up_axis: str = "z",
    supersample: int = 2,
    overwrite: bool = False,
    progress: bool = True,
    max_objects: int | None = None,
    shard: tuple[int, int] | None = None,
    train_categories: str = "protocol",
) -> Path:
    """Render (or complete) the benchmark dataset under ``out_dir``; returns ``out_dir``.

    Args:
        out_dir: dataset root; one folder per split is written below it.
        objects_per_category: one count for every split, or ``{split: count}`` (splits not
            listed are skipped unless ``splits`` names them).
        image_size: square image side in pixels.
        seed: the dataset seed (objects, cameras, lights).
        workers: worker processes, each with its own GL context; 0 renders in this process.
        splits: subset of ``train``, ``novel_instances``, ``unseen`` (default: the counted ones).
        source: ``procedural``, ``folder`` or ``shapenet`` (``source_root`` for the last two).
        categories: restrict to these category names.
        up_axis: up axis of folder meshes ("z", "y" or "x").
        supersample: anti-aliasing factor (rendered at this multiple of the size).
        overwrite: replace a dataset rendered with different settings.
        progress: show a progress bar.
        max_objects: stop after rendering this many new objects (for tests of resumption).
        shard: ``(i, n)``: render only the objects whose position in the plan (all splits, in
            order) is ``i`` modulo ``n``, so ``n`` jobs writing into the same ``out_dir`` make
            one dataset together without overlap. Each split's metadata is written by whichever
            job completes it; running once more without ``shard`` (a no-op when complete)
            indexes it too. The result is byte-identical to an unsharded render.
        train_categories: ``protocol`` (the paper's 13 training categories) or ``all`` (the
            unseen categories too, with instances disjoint from the ``unseen`` split's; for a
            model meant for users, whose unseen-category figures then measure new instances
            of seen categories).

    Calling it again on a complete dataset is a fast no-op; on an interrupted one it renders
    only the missing objects. Raises :class:`DatasetRenderError` if some objects failed.
    """
    out_dir = Path(out_dir)
    if shard is not None:
        index, count = shard
        if not 0 <= index < count:
            raise ValueError(f"shard {index}/{count}: need 0 <= index < count")
        if overwrite:
            raise ValueError("overwrite with a shard would delete the other shards' objects")
    if splits is None:
        splits = SPLITS if isinstance(objects_per_category, int) else list(objects_per_category)
    splits = [s for s in SPLITS if s in set(splits)]
    counts = _normalise_counts(objects_per_category, splits)
    root_str = None if source_root is None else str(Path(source_root).expanduser().resolve())
    manifest = _manifest(image_size, seed, source, root_str, supersample, categories, train_categories)
    sources = collect_sources(source, source_root, categories, up_axis)
    if source in COMPOSITE_FAMILIES and train_categories != "all" and "train" in splits:
        raise ValueError(
            f"{out_dir}: the {source} source is none of the paper's 13 training categories, so "
            f"its train split would be empty; give train_categories='all' (--train-categories all)")
    if sources is not None and train_categories == "all" and "unseen" in splits:
        raise ValueError(
            f"{out_dir}: train_categories='all' trains on every model of the {source} source, so "
            f"its unseen split would hold the training models; render the unseen split of other "
            f"meshes into another root")
    plans = {s: plan_split(s, counts[s], seed, sources, categories, train_categories) for s in splits}

    if overwrite and out_dir.exists():
        for s in splits:
            shutil.rmtree(out_dir / s, ignore_errors=True)
    if all(split_is_complete(out_dir / s, plans[s]) for s in splits) and not overwrite:
        manifest_path = out_dir / MANIFEST_NAME
        if manifest_path.exists() and json.loads(manifest_path.read_text()) == manifest:
            return out_dir
    _check_manifest(out_dir, manifest, overwrite)

    todo: list[tuple[str, ObjectSpec]] = []
    position = 0  # of the object in the whole plan: what a shard is chosen by
    for s in splits:
        images = out_dir / s / "images"
        images.mkdir(parents=True, exist_ok=True)
        mine = set()
        for spec in plans[s]:
            if shard is None or position % shard[1] == shard[0]:
                mine.add(spec.idx)
            position += 1
        for stale in images.glob(".tmp-*"):  # left by an interrupted run of this shard
            if _tmp_object_idx(stale) in mine:
                shutil.rmtree(stale, ignore_errors=True)
        for spec in plans[s]:
            if spec.idx not in mine:
                continue
            folder = images / f"{spec.idx:06d}"
            if not folder.is_dir():
                todo.append((str(out_dir / s), spec))
            elif _recorded_obj_id(folder) != spec.obj_id:
                raise ValueError(
                    f"{folder} holds {_recorded_obj_id(folder)!r}, the plan puts {spec.obj_id!r} "
                    "there: the folder was written with other settings; use another --out or "
                    "--overwrite"
                )
    if max_objects is not None:
        todo = todo[:max_objects]

    failures = _run(todo, image_size, supersample, workers, progress)
    if failures:
        lines = "\n  ".join(failures[:20])
        more = f"\n  ... and {len(failures) - 20} more" if len(failures) > 20 else ""
        raise DatasetRenderError(
            f"{len(failures)} object(s) failed and were not written:\n  {lines}{more}"
        )
    for s in splits:
        _write_metadata(out_dir / s, plans[s])
    return out_dir


def _tmp_object_idx(path: Path) -> int | None:
    """The object index of a temporary folder ``.tmp-{idx:06d}-{pid}`` (None if not one)."""
    parts = path.name.split("-")
    return int(parts[1]) if len(parts) == 3 and parts[1].isdigit() else None


def _run(todo, image_size: int, supersample: int, workers: int, progress: bool) -> list[str]:
    from nope_pl.progress import Progress

    failures: list[str] = []
    if not todo:
        return failures
    bar = Progress(len(todo), "render", "obj", disable=not progress)
    if workers <= 0:
        # in this process: the one-thread setting of a worker must not outlive the render (a
        # `fit` that renders its data in-process would otherwise train on one thread)
        threads = (torch.get_num_threads(), cv2.getNumThreads())
        _worker_init(image_size, supersample)
        try:
            for task in todo:
                _, err = _worker_task(task)
                if err:
                    failures.append(err)
                bar.update(1)
        finally:
            _WORKER.pop("renderer").release()
            torch.set_num_threads(threads[0])
            cv2.setNumThreads(threads[1])
    else:
        ctx = mp.get_context(_start_method())
        chunk = max(1, min(8, len(todo) // (4 * workers)))
        chunks = [todo[i : i + chunk] for i in range(0, len(todo), chunk)]
        with ctx.Pool(
            workers, initializer=_worker_init, initargs=(image_size, supersample)
        ) as pool:
            results = pool.imap_unordered(_worker_chunk, chunks)  # chunksize 1: has a timeout
            for _ in range(len(chunks)):
                try:
                    done = next_result(results, TASK_TIMEOUT_S)
                except mp.TimeoutError:
                    raise RuntimeError(
                        f"no object finished in {TASK_TIMEOUT_S} s: a worker is stuck (a GL "
                        "driver that does not survive fork? try workers=0); finished objects "
                        "are kept, re-run to resume"
                    ) from None
                failures += [err for _, err in done if err]
                bar.update(len(done))
    bar.close()
    return failures


def next_result(results, timeout_s: float, poll_s: float = _POLL_S, clock=time.monotonic):
    """The next result of a pool's ``imap`` iterator, or :class:`multiprocessing.TimeoutError`
    once the workers have had ``timeout_s`` seconds of running time without finishing one.

    The wait is cut into ``poll_s`` slices and a slice counts for at most twice its length: a
    render whose processes were stopped (``kill -STOP`` while a benchmark runs, a suspended
    laptop) wakes up long after one slice began, and that time is not the workers' fault; a
    single ``next(timeout=600)`` declared such a render stuck the moment it was continued.
    """
    waited = 0.0
    while True:
        start = clock()
        try:
            return results.next(timeout=poll_s)
        except mp.TimeoutError:
            waited += min(clock() - start, 2 * poll_s)
            if waited >= timeout_s:
                raise


def _recorded_obj_id(folder: Path) -> str | None:
    try:
        return json.loads((folder / RECORD_NAME).read_text()).get("obj_id")
    except (OSError, json.JSONDecodeError):
        return None


def _write_metadata(split_dir: Path, plan: list[ObjectSpec]) -> None:
    """Assemble ``metaData_shapeNet.json`` from the per-object records, if all exist."""
    records = []
    for spec in plan:
        f = split_dir / "images" / f"{spec.idx:06d}" / RECORD_NAME
        if not f.exists():
            return  # incomplete (e.g. max_objects): leave no metadata behind
        records.append(json.loads(f.read_text()))
    _atomic_write_json(split_dir / METADATA_NAME, records)


def describe(out_dir: str | Path) -> str:
    """One line per split: objects and images present."""
    out_dir = Path(out_dir)
    lines = []
    for s in SPLITS:
        meta = out_dir / s / METADATA_NAME
        if meta.exists():
            n = len(json.loads(meta.read_text()))
            lines.append(f"{s}: {n} objects, {n * (NUM_REF_VIEWS + NUM_QUERY_VIEWS)} images")
    return "\n".join(lines)

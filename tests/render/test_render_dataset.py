"""The dataset writer: layout and records, camera protocol, determinism, resume, failures."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from nope_pl.geometry import Symmetry, is_rotation
from nope_pl.render import (
    CATEGORIES,
    METADATA_NAME,
    DatasetRenderError,
    default_camera_distance,
    default_intrinsics,
    egl_available,
    load_record_mesh,
    plan_split,
    render_dataset,
)
from nope_pl.render.dataset import SPLITS

_OK, _WHY = egl_available()
needs_gl = pytest.mark.skipif(not _OK, reason=f"EGL unavailable: {_WHY[:200]}")

SIZE = 32
COUNTS = {"train": 2, "novel_instances": 1, "unseen": 2}
CATS = ["chair", "table", "mug"]  # two training categories, one unseen


def _render(out, **kw):
    args = dict(
        objects_per_category=COUNTS,
        image_size=SIZE,
        seed=3,
        workers=0,
        categories=CATS,
        progress=False,
    )
    args.update(kw)
    return render_dataset(out, **args)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    if not _OK:
        pytest.skip(f"EGL unavailable: {_WHY[:200]}")
    return _render(tmp_path_factory.mktemp("ds") / "bench")


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


@needs_gl
def test_layout_and_records_follow_the_dataset_format(dataset):
    for split in SPLITS:
        records = json.loads((dataset / split / METADATA_NAME).read_text())
        names = {
            "train": ["chair", "table"],
            "novel_instances": ["chair", "table"],
            "unseen": ["mug"],
        }[split]
        assert len(records) == COUNTS[split] * len(names)
        assert [r["category_name"] for r in records[: len(names)]] == names  # interleaved
        assert len({r["obj_id"] for r in records}) == len(records)
        for idx, r in enumerate(records):
            assert r["category"] == CATEGORIES[r["category_name"]].synset
            assert 0.5 < r["diameter"] <= 1.0 + 1e-9
            Symmetry.from_dict(r["symmetry"])  # a valid record
            assert r["mesh_source"]["kind"] == "procedural"
            assert r["obj_id"] == f"{r['category_name']}_{r['mesh_source']['seed']}"
            folder = dataset / split / "images" / f"{idx:06d}"
            for v in range(5):
                for kind in ("ref", "query"):
                    img = cv2.imread(str(folder / f"{v:06d}_{kind}.png"), cv2.IMREAD_UNCHANGED)
                    assert img.shape == (SIZE, SIZE, 4) and img.dtype == np.uint8
                    assert img[0, 0, 3] == 0 and img[..., 3].max() == 255  # transparent bg
            poses = np.load(folder / "poses.npz")
            assert poses["ref"].shape == (5, 4, 4) and poses["query"].shape == (5, 4, 4)
            np.testing.assert_allclose(poses["K"], default_intrinsics(SIZE).numpy(), rtol=1e-6)


@needs_gl
def test_written_poses_are_upper_hemisphere_look_at_cameras(dataset):
    K = default_intrinsics(SIZE).numpy()
    for folder in sorted((dataset / "train" / "images").iterdir()):
        poses = np.load(folder / "poses.npz")
        T = torch.from_numpy(np.concatenate([poses["ref"], poses["query"]])).double()
        R, t = T[:, :3, :3], T[:, :3, 3]
        assert is_rotation(R, atol=1e-5).all()
        centres = -(R.transpose(1, 2) @ t.unsqueeze(-1)).squeeze(-1)
        np.testing.assert_allclose(centres.norm(dim=1), default_camera_distance(), atol=1e-5)
        assert (centres[:, 2] >= -1e-5).all()  # upper hemisphere
        np.testing.assert_allclose(R[:, 0, 2], 0, atol=1e-5)  # no roll: image x is horizontal
        uv = (torch.from_numpy(K).double() @ t.T).T  # the object centre (origin) projects ...
        np.testing.assert_allclose(uv[:, :2] / uv[:, 2:], (SIZE - 1) / 2, atol=1e-3)  # to centre
        for v in range(5):
            a = cv2.imread(str(folder / f"{v:06d}_ref.png"), cv2.IMREAD_UNCHANGED)[..., 3]
            ys, xs = np.nonzero(a > 127)
            box_centre = np.array([(xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2])
            assert np.abs(box_centre - (SIZE - 1) / 2).max() < SIZE * 0.2


@needs_gl
def test_held_out_instances_differ_and_meshes_can_be_rebuilt(dataset):
    train = json.loads((dataset / "train" / METADATA_NAME).read_text())
    novel = json.loads((dataset / "novel_instances" / METADATA_NAME).read_text())
    assert not {r["obj_id"] for r in train} & {r["obj_id"] for r in novel}
    r = novel[0]
    mesh = load_record_mesh(r)
    expected = CATEGORIES[r["category_name"]].generate(r["mesh_source"]["seed"]).mesh
    np.testing.assert_array_equal(mesh.vertices, expected.vertices)


@needs_gl
def test_a_complete_dataset_is_a_no_op(dataset):
    """Nothing is rendered or rewritten (no timing asserted: machines vary)."""
    before = {p: p.stat().st_mtime_ns for p in dataset.rglob("*") if p.is_file()}
    _render(dataset)
    assert {p: p.stat().st_mtime_ns for p in dataset.rglob("*") if p.is_file()} == before


@needs_gl
def test_resume_after_an_interruption_gives_the_same_dataset(dataset, tmp_path):
    out = tmp_path / "resumed"
    _render(out, max_objects=3)  # "interrupted" after 3 of the 4 training objects
    assert not (out / "train" / METADATA_NAME).exists()  # no metadata for a partial split
    stale = out / "train" / "images" / ".tmp-000003-12345"  # a crash mid-object
    stale.mkdir()
    (stale / "000000_ref.png").write_bytes(b"half a png")
    _render(out, workers=2)  # resumed in worker processes: same bytes as in-process
    assert _files(out) == _files(dataset)


@needs_gl
def test_an_object_out_of_frame_is_caught_and_not_written(tmp_path, monkeypatch):
    import nope_pl.render.dataset as ds

    real = ds.build_mesh

    def shifted(mesh_source):
        mesh, sym = real(mesh_source)
        if mesh_source["category_name"] == "mug":
            mesh = mesh.copy()
            mesh.vertices = np.asarray(mesh.vertices) + [0.0, 0.0, 0.9]  # not normalised
        return mesh, sym

    monkeypatch.setattr(ds, "build_mesh", shifted)
    out = tmp_path / "broken"
    with pytest.raises(DatasetRenderError, match="mug_"):
        _render(out, splits=["unseen"])
    assert not (out / "unseen" / METADATA_NAME).exists()
    assert not any((out / "unseen" / "images").iterdir())


@needs_gl
def test_other_settings_in_an_existing_folder_are_refused(dataset):
    with pytest.raises(ValueError, match="other settings"):
        _render(dataset, image_size=SIZE + 16)
    with pytest.raises(ValueError, match="other settings"):  # would shift the object indices
        _render(dataset, categories=["chair", "mug"])


def test_plans_are_deterministic_and_larger_counts_only_append():
    a = plan_split("train", 3, seed=5)
    b = plan_split("train", 5, seed=5)
    assert a == plan_split("train", 3, seed=5)
    assert [s.obj_id for s in b[: len(a)]] == [s.obj_id for s in a]
    assert [s.idx for s in b] == list(range(len(b)))
    assert plan_split("train", 3, seed=6)[0].obj_id != a[0].obj_id
    novel = plan_split("novel_instances", 5, seed=5)
    assert not {s.obj_id for s in b} & {s.obj_id for s in novel}
    assert {s.category_name for s in plan_split("unseen", 1)} == set(
        name for name, c in CATEGORIES.items() if c.split == "unseen"
    )


@needs_gl
def test_two_shards_and_an_index_run_equal_one_render(dataset, tmp_path):
    """`render --shard 0/2` and `--shard 1/2` into one folder, then the unsharded command:
    byte for byte the dataset of a single unsharded render."""
    from nope_pl.render.cli import main as render_main

    out = tmp_path / "sharded"
    common = ["--out", str(out), "--train", "2", "--novel-instances", "1", "--unseen", "2",
              "--image-size", str(SIZE), "--seed", "3", "--workers", "0", "--categories",
              ",".join(CATS), "--no-progress"]
    assert render_main([*common, "--shard", "1/2"]) == 0
    first = {p.name for p in (out / "train" / "images").iterdir()}
    assert first and not (out / "train" / METADATA_NAME).exists()  # half a split: not indexed
    # a stale temporary of the OTHER shard is left alone by this one
    other = out / "train" / "images" / ".tmp-000000-999999"
    other.mkdir()
    assert render_main([*common, "--shard", "1/2"]) == 0 and other.exists()
    other.rmdir()
    assert render_main([*common, "--shard", "0/2"]) == 0
    assert not first & {p.name for p in (out / "train" / "images").iterdir()} - first  # no overlap
    assert render_main(common) == 0  # the index step: nothing left to render
    assert _files(out) == _files(dataset)


def test_bad_shards_are_refused():
    from nope_pl.render.cli import build_render_parser

    for bad in ("2/2", "1", "a/b", "0/0"):
        with pytest.raises(SystemExit):
            build_render_parser().parse_args(["--shard", bad])


def test_training_on_all_categories_never_repeats_an_unseen_evaluation_object():
    """``train_categories="all"`` (a model for users): the unseen categories join ``train``
    with instances disjoint from the ``unseen`` split's; the protocol categories' training
    objects and the evaluation splits are those of the protocol render."""
    from nope_pl.render import TRAIN_CATEGORIES, UNSEEN_CATEGORIES

    general = plan_split("train", 4, seed=0, train_categories="all")
    protocol = plan_split("train", 4, seed=0)
    unseen = plan_split("unseen", 50, seed=0)
    assert {s.category_name for s in general} == set(TRAIN_CATEGORIES) | set(UNSEEN_CATEGORIES)
    assert not {s.obj_id for s in general} & {s.obj_id for s in unseen}
    assert not {s.view_seed for s in general} & {s.view_seed for s in unseen}
    assert [s.obj_id for s in protocol] == [s.obj_id for s in general
                                            if s.category_name in TRAIN_CATEGORIES]
    with pytest.raises(ValueError, match="train_categories"):
        plan_split("train", 1, seed=0, train_categories="everything")


@needs_gl
def test_the_manifest_records_a_general_render(tmp_path):
    out = _render(tmp_path / "general", objects_per_category={"train": 1}, train_categories="all")
    manifest = json.loads((out / "render_config.json").read_text())
    assert manifest["train_categories"] == "all"
    records = json.loads((out / "train" / METADATA_NAME).read_text())
    assert "mug" in {r["category_name"] for r in records}  # an unseen category, in train
    with pytest.raises(ValueError, match="other settings"):
        _render(out, objects_per_category={"train": 1})  # a protocol render into it


@needs_gl
def test_an_in_process_render_gives_the_threads_back(tmp_path):
    """workers=0 renders in this process with a worker's one-thread setting; afterwards torch
    has its threads again (a `fit` that renders its data in-process trains at full speed)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        _render(tmp_path / "ds", objects_per_category={"train": 1}, categories=["chair"],
                splits=["train"])
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


class _Clock:
    """A fake monotonic clock the fake pool advances."""

    def __init__(self):
        self.now = 0.0


class _NeverDone:
    """A pool iterator whose workers never finish; each wait advances the fake clock by
    ``slices`` (one by one), as a stopped-and-continued process would see it."""

    def __init__(self, clock, slices):
        self.clock, self.slices, self.calls = clock, list(slices), 0

    def next(self, timeout):
        import multiprocessing as mp

        self.calls += 1
        self.clock.now += self.slices.pop(0) if self.slices else timeout
        raise mp.TimeoutError


def test_the_stuck_worker_watchdog_does_not_count_time_the_render_was_stopped():
    """A render paused with ``kill -STOP`` for longer than the watchdog's timeout continued
    without being declared stuck; workers that really finish nothing still are, after the
    timeout's worth of running time."""
    import multiprocessing as mp

    from nope_pl.render.dataset import next_result

    clock = _Clock()
    stopped = _NeverDone(clock, [5.0, 3600.0])  # one normal slice, then an hour stopped
    with pytest.raises(mp.TimeoutError):
        next_result(stopped, timeout_s=60, poll_s=5.0, clock=lambda: clock.now)
    # 5 + 10 (the stopped slice counts twice its length at most) + 5 s slices up to 60 s
    assert stopped.calls == 2 + 9
    assert clock.now == pytest.approx(3605.0 + 9 * 5.0)

    class _DoneThird(_NeverDone):
        def next(self, timeout):
            if self.calls == 2:
                return "result"
            return super().next(timeout)

    assert next_result(_DoneThird(clock, [5.0, 3600.0]), timeout_s=60, poll_s=5.0,
                       clock=lambda: clock.now) == "result"

"""Mesh sources beyond the procedural set: a folder of meshes and the ShapeNetCore v2 layout."""

import json

import numpy as np
import pytest
import trimesh

from nope_pl.render import (
    METADATA_NAME,
    egl_available,
    load_mesh_file,
    load_record_mesh,
    render_dataset,
)
from nope_pl.render.sources import folder_sources, shapenet_sources

_OK, _WHY = egl_available()
needs_gl = pytest.mark.skipif(not _OK, reason=f"EGL unavailable: {_WHY[:200]}")


def _tall_box(axis: int, offset=(3.0, -2.0, 5.0)) -> trimesh.Trimesh:
    extents = [0.2, 0.3, 0.4]
    extents[axis] = 2.0  # long along ``axis``
    m = trimesh.creation.box(extents=extents)
    m.apply_translation(offset)
    m.visual.vertex_colors = np.tile([200, 40, 40, 255], (len(m.vertices), 1))
    return m


@pytest.fixture
def mesh_folder(tmp_path):
    root = tmp_path / "meshes"
    (root / "mug").mkdir(parents=True)
    (root / "chair").mkdir()
    (root / "widget").mkdir()
    _tall_box(2).export(root / "mug" / "a.ply")
    _tall_box(2, (0, 0, 0)).export(root / "mug" / "b.stl")
    for k in range(3):
        _tall_box(2, (k, 0, 0)).export(root / "chair" / f"c{k}.obj")
    _tall_box(2).export(root / "widget" / "w.glb")
    (root / "widget" / "symmetry.json").write_text(
        json.dumps({"kind": "discrete", "axis": [0, 0, 1], "order": 2})
    )
    (root / "mug" / "notes.txt").write_text("not a mesh")
    return root


def test_file_meshes_are_normalised_and_turned_z_up(mesh_folder, tmp_path):
    m = load_mesh_file(mesh_folder / "mug" / "a.ply")
    v = np.asarray(m.vertices)
    np.testing.assert_allclose((v.min(0) + v.max(0)) / 2, 0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(v.max(0) - v.min(0)), 1, atol=1e-9)
    assert np.argmax(v.max(0) - v.min(0)) == 2
    assert np.asarray(m.visual.vertex_colors)[0, 0] == 200  # colours survive
    # a y-up file (ShapeNet convention): its long +y axis becomes +z
    _tall_box(1).export(tmp_path / "yup.obj")
    v = np.asarray(load_mesh_file(tmp_path / "yup.obj", up_axis="y").vertices)
    assert np.argmax(v.max(0) - v.min(0)) == 2


def test_folder_sources_list_meshes_per_category(mesh_folder):
    found = folder_sources(mesh_folder)
    assert sorted(found) == ["chair", "mug", "widget"]
    assert [s.obj_id for s in found["mug"]] == ["mug_a", "mug_b"]
    assert found["widget"][0].symmetry.kind == "discrete"
    assert found["mug"][0].symmetry.kind == "none"
    assert found["mug"][0].mesh_source["kind"] == "file"


@needs_gl
def test_a_folder_renders_through_the_same_pipeline(mesh_folder, tmp_path):
    out = render_dataset(
        tmp_path / "ds",
        {"train": 3, "novel_instances": 1, "unseen": 2},
        image_size=32,
        workers=0,
        source="folder",
        source_root=mesh_folder,
        progress=False,
    )
    train = json.loads((out / "train" / METADATA_NAME).read_text())
    novel = json.loads((out / "novel_instances" / METADATA_NAME).read_text())
    unseen = json.loads((out / "unseen" / METADATA_NAME).read_text())
    assert {r["category_name"] for r in train} == {"chair"}
    assert len(train) == 2 and len(novel) == 1  # one of the three chairs is held out
    assert not {r["obj_id"] for r in train} & {r["obj_id"] for r in novel}
    assert {r["category_name"] for r in unseen} == {"mug", "widget"}
    widget = next(r for r in unseen if r["category_name"] == "widget")
    assert widget["category"] == "widget" and widget["symmetry"]["order"] == 2
    mug = next(r for r in unseen if r["category_name"] == "mug")
    assert mug["category"] == "03797390"
    assert len(load_record_mesh(mug).faces) == 12


def test_shapenet_layout_maps_synsets_to_names(tmp_path):
    root = tmp_path / "ShapeNetCore.v2"
    for synset, model in (
        ("03797390", "m1"),
        ("02876657", "b1"),
        ("02876657", "b2"),
        ("99999999", "x"),
    ):
        d = root / synset / model / "models"
        d.mkdir(parents=True)
        _tall_box(1).export(d / "model_normalized.obj")
    found = shapenet_sources(root)
    assert sorted(found) == ["bottle", "mug"]
    assert [s.obj_id for s in found["bottle"]] == ["b1", "b2"]
    assert found["bottle"][0].symmetry.kind == "continuous"  # the paper's symmetric category
    assert found["mug"][0].mesh_source["up_axis"] == "y"
    v = np.asarray(load_record_mesh({"mesh_source": found["mug"][0].mesh_source}).vertices)
    assert np.argmax(v.max(0) - v.min(0)) == 2


def test_source_json_records_provenance_per_mesh_and_its_up_axis(mesh_folder):
    (mesh_folder / "widget" / "source.json").write_text(json.dumps(
        {"source": "some package 1.0, data/w.glb", "licence": "zlib", "up_axis": "y"}))
    found = folder_sources(mesh_folder)
    widget = found["widget"][0].mesh_source
    assert widget["provenance"] == {"source": "some package 1.0, data/w.glb", "licence": "zlib"}
    assert widget["up_axis"] == "y"  # the folder's own, over the command's default
    assert "provenance" not in found["mug"][0].mesh_source
    (mesh_folder / "mug" / "source.json").write_text(json.dumps({"licence": ["not", "a string"]}))
    with pytest.raises(ValueError, match=r"mug/source.json: expected an object of strings"):
        folder_sources(mesh_folder)
    (mesh_folder / "mug" / "source.json").write_text(json.dumps({"up_axis": "w"}))
    with pytest.raises(ValueError, match="up_axis 'w'"):
        folder_sources(mesh_folder)


@needs_gl
def test_the_provenance_reaches_the_dataset_metadata(mesh_folder, tmp_path):
    (mesh_folder / "widget" / "source.json").write_text(json.dumps({"source": "pkg 2.0", "licence": "MIT"}))
    out = render_dataset(tmp_path / "ds", {"train": 1, "novel_instances": 0, "unseen": 1}, image_size=32,
                         workers=0, source="folder", source_root=mesh_folder, categories=["widget"],
                         progress=False)
    (record,) = json.loads((out / "unseen" / METADATA_NAME).read_text())
    assert record["mesh_source"]["provenance"] == {"source": "pkg 2.0", "licence": "MIT"}


def test_a_few_meshes_make_a_training_set_of_variants(mesh_folder):
    """``train_categories="all"`` with a folder: every category folder trains, and models are
    repeated as variants (other proportions and colour), deterministic and recorded."""
    from nope_pl.render.dataset import plan_split
    from nope_pl.render.sources import VARIANT_STRETCH, build_mesh

    sources = folder_sources(mesh_folder)
    plan = plan_split("train", 5, seed=0, sources=sources, train_categories="all")
    widget = [s for s in plan if s.category_name == "widget"]
    assert {s.category_name for s in plan} == {"chair", "mug", "widget"}
    assert [s.obj_id for s in widget] == ["widget_w"] + [f"widget_w_v{k}" for k in range(1, 5)]
    assert [s.mesh_source.get("variant", 0) for s in widget] == [0, 1, 2, 3, 4]
    assert len({s.view_seed for s in widget}) == 5
    assert plan == plan_split("train", 5, seed=0, sources=sources, train_categories="all")
    # the protocol default: only the paper's training categories, no repeats
    protocol = plan_split("train", 5, seed=0, sources=sources)
    assert {s.category_name for s in protocol} == {"chair"} and len(protocol) == 2

    base, _ = build_mesh(widget[0].mesh_source)
    v1, _ = build_mesh(widget[1].mesh_source)
    again, _ = build_mesh(widget[1].mesh_source)
    np.testing.assert_array_equal(v1.vertices, again.vertices)
    assert v1.faces.shape == base.faces.shape
    ext0 = np.ptp(np.asarray(base.vertices), axis=0)
    ext1 = np.ptp(np.asarray(v1.vertices), axis=0)
    np.testing.assert_allclose(np.linalg.norm(ext1), 1.0, atol=1e-9)  # re-normalised
    ratio = (ext1 / ext0) / (ext1 / ext0)[0]
    assert ratio[1] == pytest.approx(1.0)  # x and y share one factor: up-axis symmetry kept
    lo, hi = VARIANT_STRETCH
    assert lo / hi - 1e-9 <= ratio[2] <= hi / lo + 1e-9
    np.testing.assert_allclose(np.linalg.norm(v1.vertex_normals, axis=1), 1.0, atol=1e-6)
    assert not np.array_equal(np.asarray(v1.visual.vertex_colors), np.asarray(base.visual.vertex_colors))


def test_variants_refuse_what_they_would_break(mesh_folder, tmp_path):
    from nope_pl.render.dataset import plan_split

    (mesh_folder / "widget" / "symmetry.json").write_text(
        json.dumps({"kind": "discrete", "axis": [1, 0, 0], "order": 2}))
    with pytest.raises(ValueError, match="widget: symmetry axis .* not the up axis"):
        plan_split("train", 2, seed=0, sources=folder_sources(mesh_folder), train_categories="all")
    with pytest.raises(ValueError, match="unseen split would hold the training models"):
        render_dataset(tmp_path / "ds", {"train": 2, "unseen": 1}, image_size=32, workers=0,
                       source="folder", source_root=mesh_folder, train_categories="all", progress=False)


def test_composites_are_a_seeded_upright_family_rendered_as_one_category(tmp_path):
    """`--source composite`: random upright composites of primitives, one category
    ``composite`` that is none of the benchmark's, rebuilt from its record's seed."""
    from nope_pl.render.procedural.categories import CATEGORIES
    from nope_pl.render.procedural.composite import composite_object

    a, b, c = composite_object(7), composite_object(7), composite_object(8)
    np.testing.assert_array_equal(a.vertices, b.vertices)  # a pure function of the seed
    assert a.vertices.shape != c.vertices.shape or not np.allclose(a.vertices, c.vertices)
    lo, hi = a.bounds
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)  # normalised like every object
    assert np.linalg.norm(hi - lo) == pytest.approx(1.0, abs=1e-6)
    for seed in range(6):  # it stands: the base's flat bottom is the lowest face, facing down
        m = composite_object(seed)
        bottom = m.vertices[:, 2] < m.bounds[0, 2] + 1e-6
        assert bottom.sum() >= 3 and m.vertex_normals[bottom][:, 2].min() < -0.95, seed
    assert "composite" not in CATEGORIES
    out = render_dataset(tmp_path / "ds", {"train": 3}, image_size=32, workers=0, splits=["train"],
                         source="composite", train_categories="all", progress=False)
    records = json.loads((out / "train" / METADATA_NAME).read_text())
    assert [r["category_name"] for r in records] == ["composite"] * 3
    assert len({r["mesh_source"]["seed"] for r in records}) == 3
    assert all(r["mesh_source"]["kind"] == "composite" and "licence" in r["mesh_source"]["provenance"]
               for r in records)
    rebuilt = load_record_mesh(records[0])
    np.testing.assert_array_equal(rebuilt.vertices, composite_object(records[0]["mesh_source"]["seed"]).vertices)
    with pytest.raises(ValueError, match="train_categories='all'"):
        render_dataset(tmp_path / "ds2", {"train": 3}, image_size=32, workers=0, splits=["train"],
                       source="composite", progress=False)


def _underside_heights(mesh: trimesh.Trimesh, n: int = 11) -> np.ndarray:
    """Height (fraction of the object's height) of the lowest surface above each of ``n x n``
    points of the ground inside the xy bounding box (a vertical ray: the triangles whose xy
    projection holds the point, their plane's z there); NaN where nothing is above."""
    lo, hi = mesh.bounds
    xs, ys = np.meshgrid(np.linspace(lo[0], hi[0], n + 2)[1:-1], np.linspace(lo[1], hi[1], n + 2)[1:-1])
    p = np.stack([xs.ravel(), ys.ravel()], -1)[:, None]  # (P, 1, 2)
    tri = mesh.triangles  # (F, 3, 3)
    a, b, c = tri[None, :, 0, :2], tri[None, :, 1, :2], tri[None, :, 2, :2]
    det = (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (c[..., 0] - a[..., 0]) * (b[..., 1] - a[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        u = ((p[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (c[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1])) / det
        v = ((b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (p[..., 0] - a[..., 0]) * (b[..., 1] - a[..., 1])) / det
        inside = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1)
        z = (1 - u - v) * tri[None, :, 0, 2] + u * tri[None, :, 1, 2] + v * tri[None, :, 2, 2]
    first = np.where(inside, z, np.inf).min(1)
    first[np.isinf(first)] = np.nan
    return (first - lo[2]) / (hi[2] - lo[2])


def _render_family(tmp_path, family: str) -> list[dict]:
    """Two training objects of a generated family through the dataset writer: one category of
    the family's name, each record's mesh rebuilt from its `mesh_source` is the generator's for
    that seed. Returns the records."""
    from nope_pl.render.procedural.composite import COMPOSITE_FAMILIES

    out = render_dataset(tmp_path / "ds", {"train": 2}, image_size=32, workers=0, splits=["train"],
                         source=family, train_categories="all", progress=False)
    records = json.loads((out / "train" / METADATA_NAME).read_text())
    assert [r["category_name"] for r in records] == [family] * 2
    assert records[0]["mesh_source"]["kind"] == family
    np.testing.assert_array_equal(load_record_mesh(records[0]).vertices,
                                  COMPOSITE_FAMILIES[family](records[0]["mesh_source"]["seed"]).vertices)
    return records


def test_framed_composites_are_raised_off_the_ground(tmp_path):
    """`--source framed`: the second composite grammar holds a body off the ground (legs, a
    pedestal, runners), which a stacked composite never does: under most of its footprint the
    first surface above the ground is well up the object. Seeded, normalised, its own category, rebuilt from the record."""
    from nope_pl.render.procedural.composite import (
        COMPOSITE_FAMILIES,
        composite_object,
        framed_object,
    )

    a, b = framed_object(3), framed_object(3)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    assert not np.array_equal(framed_object(3).vertices[:10], composite_object(3).vertices[:10])
    raised, stacked = [], []
    for seed in range(8):
        m = framed_object(seed)
        lo, hi = m.bounds
        np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)
        assert np.linalg.norm(hi - lo) == pytest.approx(1.0, abs=1e-6)
        raised.append(np.nanmean(_underside_heights(m) > 0.1))
        stacked.append(np.nanmean(_underside_heights(composite_object(seed)) > 0.1))
    assert min(raised) > 0.3 and np.mean(raised) > 0.5, raised  # a gap under the object (0.62)
    assert np.mean(stacked) < 0.25, stacked  # a composite stands on its base (0.14)
    assert set(COMPOSITE_FAMILIES) == {"composite", "framed", "bilateral", "faced"}
    records = _render_family(tmp_path, "framed")
    assert "licence" in records[0]["mesh_source"]["provenance"]
    with pytest.raises(ValueError, match="the framed source is none of the paper's 13"):
        render_dataset(tmp_path / "ds2", {"train": 2}, image_size=32, workers=0, splits=["train"],
                       source="framed", progress=False)


def test_bilateral_composites_are_mirror_symmetric_with_unlike_ends(tmp_path):
    """`--source bilateral`: the third grammar is mirror-symmetric across the x-z plane in
    shape (the first surface above every ground point equals its mirror point's, exactly) and
    in colour (its textures read (x, |y|, z)), while its two ends differ (the footprint turned
    180 degrees about +z is not the footprint): a view and the view from the mirrored camera
    are mirror images, a view and the view from behind are not."""
    from nope_pl.render.procedural.composite import bilateral_object, composite_object
    from nope_pl.render.procedural.textures import Checker

    np.testing.assert_array_equal(bilateral_object(5).vertices, bilateral_object(5).vertices)
    n = 15
    for seed in range(6):
        m = bilateral_object(seed)
        lo, hi = m.bounds
        np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)
        assert np.linalg.norm(hi - lo) == pytest.approx(1.0, abs=1e-6)
        H = _underside_heights(m, n).reshape(n, n)  # rows: y, columns: x
        np.testing.assert_allclose(H, H[::-1], atol=1e-9, equal_nan=True, err_msg=f"seed {seed}")
        turned = H[::-1, ::-1]  # 180 degrees about +z
        assert np.mean(np.isnan(H) != np.isnan(turned)) > 0.05, seed  # front is not back
    asym = _underside_heights(composite_object(1), n).reshape(n, n)
    assert np.nanmax(np.abs(asym - asym[::-1])) > 0.1  # the stacked grammar is not symmetric
    p = np.random.default_rng(0).uniform(-0.5, 0.5, (50, 3))
    tex = Checker(colour=(1, 0, 0), colour2=(0, 0, 1), period=0.07, mirror_y=True, seed=3)
    np.testing.assert_array_equal(tex(p), tex(p * [1, -1, 1]))
    assert not np.array_equal(Checker(period=0.07, seed=3)(p), Checker(period=0.07, seed=3)(p * [1, -1, 1]))
    _render_family(tmp_path, "bilateral")


def test_faced_composites_have_a_front_only_their_details_tell(tmp_path):
    """`--source faced`: in its design frame the body of a faced object is the same under
    x -> -x (its outline from behind is its outline from the front, mirrored), while the front
    details stand out of the +x face in colours far from the body's (value apart by 0.3 or
    more): a front view and a back view differ by the details alone. The object is then turned
    about +z at random and normalised like every family; a pure function of the seed."""
    from nope_pl.render.procedural.composite import faced_assembly, faced_object, faced_stream
    from nope_pl.render.procedural.textures import Solid, Stripes

    np.testing.assert_array_equal(faced_object(7).vertices, faced_object(7).vertices)
    fronts = []
    for seed in range(12):
        m = faced_object(seed)
        lo, hi = m.bounds
        np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)
        assert np.linalg.norm(hi - lo) == pytest.approx(1.0, abs=1e-6)
        asm = faced_assembly(faced_stream(seed))  # the object's own stream, before the turn
        body = next(p for p in asm.parts if p.name == "body")
        v = body.geom.vertices
        mirrored = v * [-1.0, 1.0, 1.0]
        gap = np.linalg.norm(mirrored[:, None] - v[None], axis=-1).min(1)  # each mirrored vertex's nearest
        assert gap.max() < 1e-4, seed  # the body is its own mirror image across x = 0 (to the sampling)
        front = [p for p in asm.parts if p.name.startswith("front")]
        assert 1 <= len(front) <= 4, seed
        body_value = max(body.texture.colour)
        for part in front:
            assert part.geom.vertices[:, 0].max() > v[:, 0].max() * 0.9 - 1e-9, (seed, part.name)  # on the +x face
            assert part.geom.vertices[:, 0].min() > 0.0, (seed, part.name)  # nothing of it behind
            assert isinstance(part.texture, Solid | Stripes)
            assert abs(max(part.texture.colour) - body_value) >= 0.3, (seed, part.name)
        fronts.append(len(front))
    assert len(set(fronts)) > 1  # the number of details varies
    _render_family(tmp_path, "faced")

"""The 23 procedural categories: registry, mesh validity, appearance, symmetry, determinism."""

import numpy as np
import pytest

from nope_pl.geometry import Symmetry
from nope_pl.render import CATEGORIES, SHAPENET_SYNSETS, TRAIN_CATEGORIES, UNSEEN_CATEGORIES

ALL = (*TRAIN_CATEGORIES, *UNSEEN_CATEGORIES)


def test_registry_has_the_papers_categories_in_order():
    assert TRAIN_CATEGORIES == (
        "airplane", "bench", "cabinet", "car", "chair", "display", "lamp", "loudspeaker",
        "rifle", "sofa", "table", "telephone", "watercraft",
    )  # fmt: skip
    assert UNSEEN_CATEGORIES == (
        "bottle", "bus", "clock", "dishwasher", "guitar", "mug", "pistol", "skateboard",
        "train", "washer",
    )  # fmt: skip
    assert list(CATEGORIES) == list(ALL)
    for name, cat in CATEGORIES.items():
        assert cat.name == name
        assert cat.split == ("train" if name in TRAIN_CATEGORIES else "unseen")
        assert cat.synset == SHAPENET_SYNSETS[name] and len(cat.synset) == 8
    assert SHAPENET_SYNSETS["airplane"] == "02691156" and SHAPENET_SYNSETS["bottle"] == "02876657"
    assert len(set(SHAPENET_SYNSETS.values())) == 23


def check_valid_instance(obj, name: str) -> None:
    mesh = obj.mesh
    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    assert np.isfinite(v).all() and v.ndim == 2 and v.shape[1] == 3
    assert f.min() >= 0 and f.max() < len(v)
    assert 50 < len(f) < 80_000, f"{name}/{obj.seed}: {len(f)} faces"
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert (area > 0).all(), f"{name}/{obj.seed}: degenerate faces"
    # normalised: bbox centred on the origin, bbox diagonal 1
    lo, hi = v.min(0), v.max(0)
    np.testing.assert_allclose((lo + hi) / 2, 0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(hi - lo), 1.0, atol=1e-9)
    normals = np.asarray(mesh.vertex_normals)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
    # appearance: per-vertex colours, opaque, and not one flat colour
    colours = np.asarray(mesh.visual.vertex_colors)
    assert colours.shape == (len(v), 4) and (colours[:, 3] == 255).all()
    distinct = np.unique(colours[:, :3] // 16, axis=0)
    assert len(distinct) >= 2, f"{name}/{obj.seed}: one flat colour"
    assert colours[:, :3].astype(float).std(0).max() > 8, f"{name}/{obj.seed}: no contrast"
    assert len(obj.part_names) >= 2
    expected = Symmetry("continuous", (0.0, 0.0, 1.0)) if name == "bottle" else Symmetry()
    assert obj.symmetry == expected
    assert obj.category_name == name


@pytest.mark.parametrize("name", ALL)
def test_instances_are_valid_coloured_normalised_meshes(name):
    for seed in range(4):
        check_valid_instance(CATEGORIES[name].generate(seed), name)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL)
def test_many_seeds_are_valid(name):
    for seed in range(100, 125):
        check_valid_instance(CATEGORIES[name].generate(seed), name)


def test_generation_is_a_pure_function_of_the_seed():
    a, b = CATEGORIES["chair"].generate(7), CATEGORIES["chair"].generate(7)
    np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
    np.testing.assert_array_equal(a.mesh.faces, b.mesh.faces)
    np.testing.assert_array_equal(a.mesh.visual.vertex_colors, b.mesh.visual.vertex_colors)
    c = CATEGORIES["chair"].generate(8)
    assert len(c.mesh.vertices) != len(a.mesh.vertices) or not np.allclose(
        c.mesh.vertices, a.mesh.vertices
    )


def test_same_seed_differs_between_categories():
    a = CATEGORIES["dishwasher"].assemble(3)
    b = CATEGORIES["washer"].assemble(3)
    assert [p.name for p in a.parts] != [p.name for p in b.parts]


@pytest.mark.parametrize("name", ALL)
def test_instances_vary_within_a_category(name):
    """Proportions or part structure change from seed to seed."""
    shapes, parts = [], set()
    for seed in range(6):
        a = CATEGORIES[name].assemble(seed)
        v = np.concatenate([p.geom.vertices for p in a.parts])
        ext = v.max(0) - v.min(0)
        shapes.append(ext / np.linalg.norm(ext))
        parts.add(tuple(p.name for p in a.parts))
    spread = np.ptp(np.stack(shapes), axis=0).max()
    assert spread > 0.02 or len(parts) > 1, f"{name}: instances look identical"


def test_symmetry_records_are_honest():
    """Only the bottle is recorded symmetric; mugs carry a handle and a decal (none)."""
    for name in ALL:
        sym = CATEGORIES[name].generate(0).symmetry
        assert sym.kind == ("continuous" if name == "bottle" else "none"), name
    mug = CATEGORIES["mug"].assemble(0)
    assert {"handle", "decal"} <= {p.name for p in mug.parts}

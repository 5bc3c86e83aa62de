"""Where object meshes come from: the procedural categories, a folder of meshes, ShapeNetCore v2.

Every source yields :class:`ObjectSource` entries (category, id, how to rebuild the mesh, and
the symmetry if the source knows it) and every mesh goes through the same preparation
(:func:`nope_pl.render.procedural.meshes.prepare_mesh`): +z up, centred on the bounding-box centre, bbox
diagonal 1. A dataset record's ``mesh_source`` is enough to rebuild its mesh
(:func:`load_record_mesh`).

Mesh sources (``mesh_source`` dicts):

- ``{"kind": "procedural", "category_name": "mug", "seed": 123}``
- ``{"kind": "file", "path": "/abs/path/model.obj", "up_axis": "z"}``; ``up_axis`` is the axis
  that points up in the file ("y" for ShapeNet, which is converted to the benchmark's +z).

Folder layout: ``<root>/<category_name>/*.{obj,ply,glb,gltf,stl,off}``; an optional
``<root>/<category_name>/symmetry.json`` (``Symmetry.to_dict()`` format, object frame after
the up-axis conversion) applies to every mesh of that category.
ShapeNetCore v2 layout: ``<root>/<synset>/<model_id>/models/model_normalized.obj`` (y up).
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from nope_pl.geometry import Symmetry
from nope_pl.render.procedural.categories import CATEGORIES, SHAPENET_SYNSETS, UNSEEN_CATEGORIES
from nope_pl.render.procedural.composite import COMPOSITE_FAMILIES
from nope_pl.render.procedural.meshes import make_mesh, normalise_vertices, prepare_mesh

__all__ = [
    "MESH_EXTENSIONS",
    "SOURCES",
    "ObjectSource",
    "folder_sources",
    "shapenet_sources",
    "load_mesh_file",
    "load_record_mesh",
    "build_mesh",
    "collect_sources",
    "composite_sources",
    "synset_of",
]

MESH_EXTENSIONS = (".obj", ".ply", ".glb", ".gltf", ".stl", ".off")
_SYNSET_TO_NAME = {v: k for k, v in SHAPENET_SYNSETS.items()}
# the paper evaluates ShapeNet bottles as symmetric about their up axis
_SHAPENET_SYMMETRY = {"bottle": Symmetry("continuous", (0.0, 0.0, 1.0))}


@dataclass(frozen=True)
class ObjectSource:
    """One object a source can provide (mesh not loaded yet)."""

    category_name: str
    obj_id: str
    mesh_source: dict
    symmetry: Symmetry | None = None  # None: the builder knows it (procedural)


def synset_of(category_name: str) -> str:
    """ShapeNet synset id of a category name (the name itself for non-ShapeNet categories)."""
    return SHAPENET_SYNSETS.get(category_name, category_name)


# up-axis conversions into the benchmark's +z-up object frame (proper rotations)
_UP_TO_Z = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),  # +y -> +z, +z -> -y
    "x": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),  # +x -> +z
}


def load_mesh_file(path: str | Path, up_axis: str = "z") -> trimesh.Trimesh:
    """Load a mesh file (or scene), rotate ``up_axis`` to +z and normalise it."""
    if up_axis not in _UP_TO_Z:
        raise ValueError(f"up_axis must be one of {sorted(_UP_TO_Z)}, got {up_axis!r}")
    loaded = trimesh.load(str(path), process=False)
    if isinstance(loaded, trimesh.Scene):
        loaded = loaded.copy()
        T = np.eye(4)
        T[:3, :3] = _UP_TO_Z[up_axis]
        loaded.apply_transform(T)
    elif isinstance(loaded, trimesh.Trimesh):
        loaded = loaded.copy()
        loaded.vertices = np.asarray(loaded.vertices) @ _UP_TO_Z[up_axis].T
    else:
        raise ValueError(f"{path}: not a triangle mesh ({type(loaded).__name__})")
    return prepare_mesh(loaded)


def build_mesh(mesh_source: dict) -> tuple[trimesh.Trimesh, Symmetry | None]:
    """Mesh of a ``mesh_source`` dict, and the symmetry the source itself knows (or None)."""
    kind = mesh_source.get("kind")
    if kind == "procedural":
        obj = CATEGORIES[mesh_source["category_name"]].generate(int(mesh_source["seed"]))
        return obj.mesh, obj.symmetry
    if kind in COMPOSITE_FAMILIES:  # composite, framed, bilateral, faced
        return COMPOSITE_FAMILIES[kind](int(mesh_source["seed"])), Symmetry()
    if kind == "mirror":  # `python -m nope_pl mirror`: the inner source reflected across x-z
        from nope_pl.render.mirror import OBJECT_MIRROR, mirror_axis

        mesh, symmetry = build_mesh(mesh_source["of"])
        mesh = mesh.copy()
        M = np.eye(4)
        M[:3, :3] = OBJECT_MIRROR
        mesh.apply_transform(M)  # trimesh re-orders the faces: the winding stays outward
        if symmetry is not None:
            symmetry = Symmetry(symmetry.kind, mirror_axis(symmetry.axis), symmetry.order)
        return mesh, symmetry
    if kind == "file":
        mesh = load_mesh_file(mesh_source["path"], mesh_source.get("up_axis", "z"))
        variant = int(mesh_source.get("variant", 0))
        key = Path(mesh_source["path"]).name
        return (mesh_variant(mesh, variant, key) if variant else mesh), None
    raise ValueError(f"unknown mesh_source kind {kind!r} in {mesh_source}")


#: stretch range of a mesh variant, horizontal and vertical factors independently (log-uniform)
VARIANT_STRETCH = (0.8, 1.25)


def mesh_variant(mesh: trimesh.Trimesh, variant: int, key: str = "") -> trimesh.Trimesh:
    """Variant ``variant`` (>= 1) of a normalised file mesh: other proportions and another colour.

    For training sets made from a few real meshes (``render --source folder --train-categories
    all``): the horizontal axes (x, y together) and the up axis (z) are stretched by two seeded
    factors in :data:`VARIANT_STRETCH` (normals transformed accordingly), the mesh
    re-normalised, and its vertex colours multiplied by a seeded colour (hue anywhere,
    saturation 0-0.7, value 0.55-1). Deterministic in ``(variant, key)``; ``key`` (the mesh's
    file name) gives each mesh its own variants. x and y share one factor,
    so a symmetry about the up axis (a torus, a 2x2 brick) is kept exactly and the mesh's
    symmetry record stays true for its variants.
    """
    import colorsys

    rng = np.random.default_rng([int(variant), zlib.crc32(key.encode()), 0x5EED])
    lo, hi = np.log(VARIANT_STRETCH)
    horizontal, vertical = np.exp(rng.uniform(lo, hi, 2))
    stretch = np.array([horizontal, horizontal, vertical])
    tint = np.array(colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0.0, 0.7), rng.uniform(0.55, 1.0)))
    vertices = np.asarray(mesh.vertices) * stretch
    normals = np.asarray(mesh.vertex_normals) / stretch  # inverse-transpose of a diagonal map
    normals /= np.linalg.norm(normals, axis=1, keepdims=True).clip(1e-12)
    colours = np.asarray(mesh.visual.vertex_colors, dtype=np.float64)[:, :3] / 255.0 * tint
    vertices, _, _ = normalise_vertices(vertices)
    return make_mesh(vertices, np.asarray(mesh.faces), normals, colours)


def load_record_mesh(record: dict) -> trimesh.Trimesh:
    """Rebuild the mesh of a dataset record (an entry of ``metaData_shapeNet.json``).

    The mesh is in the record's object frame (the frame of its ``T_cam_obj`` poses).
    """
    if "mesh_source" not in record:
        raise KeyError(
            f"record {record.get('obj_id', '?')} has no mesh_source (not written by nope_pl?)"
        )
    return build_mesh(record["mesh_source"])[0]


def _read_symmetry(folder: Path) -> Symmetry | None:
    f = folder / "symmetry.json"
    return Symmetry.from_dict(json.loads(f.read_text())) if f.exists() else None


#: per category folder: where its meshes come from, recorded with every object rendered from them
SOURCE_NAME = "source.json"


def _read_provenance(folder: Path) -> dict:
    """``<category>/source.json``: e.g. ``{"source": "pybullet 3.2.7, pybullet_data/duck.obj",
    "licence": "zlib", "up_axis": "y"}`` (``up_axis`` overrides the command's); {} without one."""
    f = folder / SOURCE_NAME
    if not f.exists():
        return {}
    try:
        data = json.loads(f.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{f}: not valid JSON ({e.msg}, line {e.lineno})") from e
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise ValueError(f"{f}: expected an object of strings, e.g. {{\"source\": ..., \"licence\": ...}}")
    if "up_axis" in data and data["up_axis"] not in _UP_TO_Z:
        raise ValueError(f"{f}: up_axis {data['up_axis']!r} is not one of {sorted(_UP_TO_Z)}")
    return data


def folder_sources(
    root: str | Path, categories: list[str] | None = None, up_axis: str = "z"
) -> dict[str, list[ObjectSource]]:
    """``<root>/<category>/*.{obj,ply,glb,...}`` -> category name -> sorted sources.

    A category folder may hold ``symmetry.json`` (its symmetry record) and ``source.json``
    (provenance: where the meshes come from and under which licence, and optionally their
    ``up_axis``); the provenance is copied into each object's ``mesh_source``, so the dataset
    metadata records it per mesh.
    """
    root = Path(root).expanduser().resolve()
    if not root.is_dir():
        raise FileNotFoundError(f"mesh folder {root} does not exist")
    out: dict[str, list[ObjectSource]] = {}
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        name = folder.name
        if categories is not None and name not in categories:
            continue
        symmetry = _read_symmetry(folder) or Symmetry()
        provenance = _read_provenance(folder)
        axis = provenance.get("up_axis", up_axis)
        extra = {k: v for k, v in provenance.items() if k != "up_axis"}
        files = sorted(p for p in folder.iterdir() if p.suffix.lower() in MESH_EXTENSIONS)
        out[name] = [
            ObjectSource(
                name,
                f"{name}_{p.stem}",
                {"kind": "file", "path": str(p), "up_axis": axis, **({"provenance": extra} if extra else {})},
                symmetry,
            )
            for p in files
        ]
    if not out:
        raise FileNotFoundError(f"no <category>/ folders with meshes under {root}")
    return out


#: the mesh sources of ``render`` / ``preview --source``
SOURCES = ("procedural", *COMPOSITE_FAMILIES, "folder", "shapenet")

#: each composite family's pool: seeds 0 .. COMPOSITE_POOL - 1 (``render`` shuffles and splits it)
COMPOSITE_POOL = 20_000
COMPOSITE_CATEGORY = "composite"


def composite_sources(family: str = COMPOSITE_CATEGORY) -> dict[str, list[ObjectSource]]:
    """A family of random composites of primitives (:mod:`nope_pl.render.procedural.composite`:
    ``composite``, stacked on a flat base; ``framed``, raised on legs, a pedestal or runners;
    ``bilateral``, mirror-symmetric with unlike ends; ``faced``, a plain body with a detailed front) as
    one category of the family's name: a shape family that is no benchmark category, for
    training (``render --source FAMILY --train-categories all``)."""
    if family not in COMPOSITE_FAMILIES:
        raise ValueError(f"unknown composite family {family!r}; expected {', '.join(COMPOSITE_FAMILIES)}")
    provenance = {"source": f"nope_pl.render.procedural.composite, {family} (generated)",
                  "licence": "generated by nope_pl"}
    return {family: [
        ObjectSource(family, f"{family}_{seed}", {"kind": family, "seed": seed, "provenance": provenance}, Symmetry())
        for seed in range(COMPOSITE_POOL)]}


def shapenet_sources(
    root: str | Path, categories: list[str] | None = None
) -> dict[str, list[ObjectSource]]:
    """ShapeNetCore v2 models of the paper's categories -> category name -> sorted sources."""
    root = Path(root).expanduser().resolve()
    if not root.is_dir():
        raise FileNotFoundError(f"ShapeNetCore folder {root} does not exist")
    out: dict[str, list[ObjectSource]] = {}
    for synset_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        name = _SYNSET_TO_NAME.get(synset_dir.name)
        if name is None or (categories is not None and name not in categories):
            continue
        symmetry = _SHAPENET_SYMMETRY.get(name, Symmetry())
        models = sorted(synset_dir.glob("*/models/model_normalized.obj"))
        out[name] = [
            ObjectSource(
                name,
                m.parent.parent.name,
                {"kind": "file", "path": str(m), "up_axis": "y"},
                symmetry,
            )
            for m in models
        ]
    if not out:
        raise FileNotFoundError(
            f"no ShapeNetCore v2 synset folders (e.g. {SHAPENET_SYNSETS['airplane']}/) under {root}"
        )
    return out


def is_unseen_category(category_name: str) -> bool:
    """Categories outside the 13 training ones go to the ``unseen`` split."""
    return category_name in UNSEEN_CATEGORIES or category_name not in CATEGORIES


def collect_sources(
    source: str, source_root: str | Path | None = None, categories: list[str] | None = None,
    up_axis: str = "z",
) -> dict[str, list[ObjectSource]] | None:
    """The objects of a ``--source`` (``render``, ``preview``): None for ``procedural`` (the
    categories' own generators), else category name -> sources. ``folder`` and ``shapenet``
    need ``source_root``."""
    if source == "procedural":
        return None
    if source in COMPOSITE_FAMILIES:
        return composite_sources(source)
    if source_root is None:
        raise ValueError(f"--source {source} needs --source-root")
    if source == "folder":
        return folder_sources(source_root, categories, up_axis=up_axis)
    if source == "shapenet":
        return shapenet_sources(source_root, categories)
    raise ValueError(f"unknown source {source!r}; expected {', '.join(SOURCES)}")

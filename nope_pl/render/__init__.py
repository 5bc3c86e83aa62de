"""Synthetic benchmark: procedural object categories, offscreen renderer, dataset writer.

Data flow: ``CATEGORIES[name].generate(seed)`` (or a mesh file) -> normalised, coloured mesh
-> :class:`Renderer` at benchmark cameras (:func:`default_intrinsics`,
:func:`default_camera_distance`) -> :func:`render_dataset` writes the layout of
``docs/dataset_format.md``; :func:`load_record_mesh` rebuilds a written object's mesh.
"""

from nope_pl.render.benchmark import benchmark_render
from nope_pl.render.dataset import (
    METADATA_NAME,
    SPLITS,
    DatasetRenderError,
    ObjectRenderError,
    plan_split,
    render_dataset,
)
from nope_pl.render.procedural.categories import (
    CATEGORIES,
    SHAPENET_SYNSETS,
    TRAIN_CATEGORIES,
    UNSEEN_CATEGORIES,
    Category,
    ProceduralObject,
)
from nope_pl.render.renderer import (
    EGLUnavailableError,
    Light,
    Renderer,
    RenderResult,
    default_camera_distance,
    default_intrinsics,
    egl_available,
    sample_light,
)
from nope_pl.render.sources import load_mesh_file, load_record_mesh

__all__ = [
    "CATEGORIES",
    "METADATA_NAME",
    "SHAPENET_SYNSETS",
    "SPLITS",
    "TRAIN_CATEGORIES",
    "UNSEEN_CATEGORIES",
    "Category",
    "benchmark_render",
    "DatasetRenderError",
    "EGLUnavailableError",
    "Light",
    "ObjectRenderError",
    "ProceduralObject",
    "RenderResult",
    "Renderer",
    "default_camera_distance",
    "default_intrinsics",
    "egl_available",
    "load_mesh_file",
    "load_record_mesh",
    "plan_split",
    "render_dataset",
    "sample_light",
]

"""Shared inputs of the inference tests (the tiny checkpoint and dataset are in tests/conftest.py)."""

from __future__ import annotations

import pytest
import torch
from cad_fixtures import CAD_OBJECT, VIEW_SIZE, cad_encoder_name  # noqa: E402,F401


@pytest.fixture(scope="session")
def cad_split(tmp_path_factory):
    """A one-object split in the dataset layout, rendered from its procedural mesh.

    Five reference and five query views on the upper hemisphere (the benchmark protocol), RGBA
    at :data:`VIEW_SIZE` px, with ``mesh_source`` so ``--record`` can rebuild the mesh.
    """
    import json

    import cv2
    import numpy as np

    from nope_pl.geometry import sample_upper_hemisphere_poses
    from nope_pl.render import CATEGORIES, Renderer, default_camera_distance, default_intrinsics

    name, seed = CAD_OBJECT
    split = tmp_path_factory.mktemp("cad_ds") / "unseen"
    obj = CATEGORIES[name].generate(seed)
    T = sample_upper_hemisphere_poses(
        10, default_camera_distance(), generator=torch.Generator().manual_seed(7)
    )
    K = default_intrinsics(VIEW_SIZE)
    with Renderer(VIEW_SIZE) as renderer:
        rgba = renderer.render(obj.mesh, T, K).rgba
    folder = split / "images" / "000000"
    folder.mkdir(parents=True)
    for v in range(10):
        kind = "ref" if v < 5 else "query"
        cv2.imwrite(
            str(folder / f"{v % 5:06d}_{kind}.png"), cv2.cvtColor(rgba[v], cv2.COLOR_RGBA2BGRA)
        )
    np.savez(folder / "poses.npz", ref=T[:5].numpy(), query=T[5:].numpy(), K=K.numpy())
    record = {
        "category": "02958343", "category_name": name, "obj_id": f"{name}_{seed}", "diameter": 1.0,
        "symmetry": obj.symmetry.to_dict(),
        "mesh_source": {"kind": "procedural", "category_name": name, "seed": seed},
    }  # fmt: skip
    (split / "metaData_shapeNet.json").write_text(json.dumps([record]))
    mesh_path = split / f"{name}_{seed}.ply"
    obj.mesh.export(mesh_path)
    return split

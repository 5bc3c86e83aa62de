"""Lay out the real object meshes that the `pybullet` wheel ships (`pybullet_data`) as a mesh
folder for `python -m nope_pl render --source folder` (docs/render.md): one category folder
per object, with `source.json` (where the mesh comes from, its licence as distributed, its up
axis) that `render` copies into every object's metadata.

    pip install pybullet==3.2.7            # not a dependency of the project (a 103 MB wheel)
    .venv/bin/python scripts/meshes/pybullet_folder.py --out data/meshes_pybullet
    .venv/bin/python -m nope_pl preview --source folder --source-root data/meshes_pybullet --out pybullet.png
    # for the paper's protocol (13 training categories), leave out the benchmark's unseen ones:
    .venv/bin/python scripts/meshes/pybullet_folder.py --out data/meshes_pybullet_nomug --exclude mug_pybullet

Only whole objects are taken (no robot parts, no terrains, not the 1,000 procedural
`random_urdfs`; `table/table.obj` is a plain box and is left out); the meshes are linked, not
copied. The up axes were set by looking at a `preview` of each. The meshes render grey: their
textures (MTL / PNG) are not read by the renderer, which uses vertex colours. None of them
belongs to the data reserved for independent evaluation.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

#: category folder -> (file in pybullet_data, up axis of the file, symmetry record or None)
OBJECTS = {
    "duck": ("duck.obj", "y", None),
    "bunny": ("bunny.obj", "y", None),
    "mug_pybullet": ("objects/mug.obj", "z", None),
    "teddy": ("teddy2_VHACD_CHs.obj", "y", None),
    "lego_brick": ("lego/lego.obj", "y", {"kind": "discrete", "axis": [0, 0, 1], "order": 4}),  # 2x2
    "torus": ("torus/torus_textured.obj", "z", {"kind": "continuous", "axis": [0, 0, 1]}),
    "tray": ("tray/tray_textured.obj", "z", None),
}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="mesh folder to create (category folders inside)")
    p.add_argument("--exclude", nargs="*", default=[], choices=sorted(OBJECTS), metavar="NAME",
                   help="objects to leave out (e.g. mug_pybullet: a mug, one of the benchmark's "
                        "unseen categories)")
    args = p.parse_args()
    try:
        import pybullet_data
    except ImportError:
        raise SystemExit("error: pybullet is not installed (pip install pybullet==3.2.7)") from None
    from importlib.metadata import version

    data = Path(pybullet_data.getDataPath())
    package = f"pybullet {version('pybullet')}"
    out = Path(args.out)
    for name, (rel, up_axis, symmetry) in OBJECTS.items():
        if name in args.exclude:
            continue
        src = data / rel
        if not src.is_file():
            print(f"skipped {name}: {src} not in this pybullet")
            continue
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        link = folder / src.name
        if not link.exists():
            os.symlink(src, link)
        (folder / "source.json").write_text(json.dumps({
            "source": f"{package}, pybullet_data/{rel}",
            "licence": f"as distributed in the {package} wheel (zlib licence of the package; no per-file licence shipped)",
            "up_axis": up_axis,
        }, indent=2) + "\n")
        if symmetry is not None:
            (folder / "symmetry.json").write_text(json.dumps(symmetry) + "\n")
        print(f"{name}: {src}")
    print(f"mesh folder -> {out}")


if __name__ == "__main__":
    main()

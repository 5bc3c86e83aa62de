"""The 23 procedural object categories of the benchmark, under the paper's names.

``CATEGORIES[name].generate(seed)`` builds one instance: a coloured, normalised
``trimesh.Trimesh`` (+z up, bbox centre at the origin, bbox diagonal 1, the category's
canonical front along +x) and its true :class:`~nope_pl.geometry.Symmetry` (of geometry *and*
appearance). Generation is a pure function of the seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import trimesh

from nope_pl.geometry import Symmetry
from nope_pl.render.procedural.assembly import Assembly
from nope_pl.render.procedural.categories import appliances, furniture, handheld, vehicles

__all__ = [
    "CATEGORIES",
    "TRAIN_CATEGORIES",
    "UNSEEN_CATEGORIES",
    "SHAPENET_SYNSETS",
    "Category",
    "ProceduralObject",
]

#: ShapeNetCore v2 synset id of every category name used by the paper.
SHAPENET_SYNSETS: dict[str, str] = {
    "airplane": "02691156",
    "bench": "02828884",
    "cabinet": "02933112",
    "car": "02958343",
    "chair": "03001627",
    "display": "03211117",
    "lamp": "03636649",
    "loudspeaker": "03691459",
    "rifle": "04090263",
    "sofa": "04256520",
    "table": "04379243",
    "telephone": "04401088",
    "watercraft": "04530566",
    "bottle": "02876657",
    "bus": "02924116",
    "clock": "03046257",
    "dishwasher": "03207941",
    "guitar": "03467517",
    "mug": "03797390",
    "pistol": "03948459",
    "skateboard": "04225987",
    "train": "04468005",
    "washer": "04554684",
}

#: The paper's 13 training categories, in its order.
TRAIN_CATEGORIES: tuple[str, ...] = (
    "airplane", "bench", "cabinet", "car", "chair", "display", "lamp", "loudspeaker", "rifle",
    "sofa", "table", "telephone", "watercraft",
)  # fmt: skip
#: The paper's 10 unseen test categories, in its order.
UNSEEN_CATEGORIES: tuple[str, ...] = (
    "bottle", "bus", "clock", "dishwasher", "guitar", "mug", "pistol", "skateboard", "train",
    "washer",
)  # fmt: skip


@dataclass(frozen=True)
class ProceduralObject:
    """One generated instance."""

    mesh: trimesh.Trimesh  # normalised, vertex colours + vertex normals
    symmetry: Symmetry  # object frame
    category_name: str
    seed: int
    part_names: tuple[str, ...]


@dataclass(frozen=True)
class Category:
    name: str
    synset: str  # ShapeNetCore v2 synset id
    split: Literal["train", "unseen"]
    build: Callable[[np.random.Generator], Assembly]  # design-frame parts + symmetry

    def assemble(self, seed: int) -> Assembly:
        """The un-normalised parts of instance ``seed`` (for inspection and tests)."""
        rng = np.random.default_rng([int(seed), _name_key(self.name)])
        return self.build(rng)

    def generate(self, seed: int) -> ProceduralObject:
        assembly = self.assemble(seed)
        return ProceduralObject(
            mesh=assembly.to_mesh(),
            symmetry=assembly.symmetry,
            category_name=self.name,
            seed=int(seed),
            part_names=tuple(p.name for p in assembly.parts),
        )


def _name_key(name: str) -> int:
    # a stable (not hash()-randomised) integer per name, so seeds differ between categories
    return int.from_bytes(name.encode(), "little") % (2**31)


_BUILDERS: dict[str, Callable[[np.random.Generator], Assembly]] = {
    "airplane": vehicles.airplane,
    "bench": furniture.bench,
    "cabinet": furniture.cabinet,
    "car": vehicles.car,
    "chair": furniture.chair,
    "display": appliances.display,
    "lamp": furniture.lamp,
    "loudspeaker": appliances.loudspeaker,
    "rifle": handheld.rifle,
    "sofa": furniture.sofa,
    "table": furniture.table,
    "telephone": appliances.telephone,
    "watercraft": vehicles.watercraft,
    "bottle": handheld.bottle,
    "bus": vehicles.bus,
    "clock": appliances.clock,
    "dishwasher": appliances.dishwasher,
    "guitar": handheld.guitar,
    "mug": handheld.mug,
    "pistol": handheld.pistol,
    "skateboard": vehicles.skateboard,
    "train": vehicles.train,
    "washer": appliances.washer,
}

#: name -> :class:`Category`, training categories first, each group in the paper's order.
CATEGORIES: dict[str, Category] = {
    name: Category(
        name=name,
        synset=SHAPENET_SYNSETS[name],
        split="train" if name in TRAIN_CATEGORIES else "unseen",
        build=_BUILDERS[name],
    )
    for name in (*TRAIN_CATEGORIES, *UNSEEN_CATEGORIES)
}

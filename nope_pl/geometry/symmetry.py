"""Object symmetry records, shared by the generators (which know them) and the metrics.

An object's symmetry is expressed in its OWN frame (object coordinates, +z up):

- ``none``: no symmetry.
- ``continuous``: invariant under any rotation about ``axis`` (e.g. a bottle about +z). Only the
  direction of that axis as seen by the camera is observable.
- ``discrete``: invariant under rotations by ``2 pi k / order`` about ``axis``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = ["Symmetry", "SymmetryKind"]

SymmetryKind = Literal["none", "continuous", "discrete"]


@dataclass(frozen=True)
class Symmetry:
    kind: SymmetryKind = "none"
    axis: tuple[float, float, float] = field(default=(0.0, 0.0, 1.0))  # object frame, unit
    order: int = 1  # for "discrete": number of equivalent poses about ``axis``

    def __post_init__(self) -> None:
        if self.kind not in ("none", "continuous", "discrete"):
            raise ValueError(f"symmetry kind must be none/continuous/discrete, got {self.kind!r}")
        if self.kind == "discrete" and self.order < 2:
            raise ValueError(f"a discrete symmetry needs order >= 2, got {self.order}")
        if len(self.axis) != 3:
            raise ValueError(f"symmetry axis must have 3 components, got {self.axis!r}")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "axis": list(self.axis), "order": self.order}

    @classmethod
    def from_dict(cls, d: dict | None) -> Symmetry:
        if not d:
            return cls()
        return cls(kind=d["kind"], axis=tuple(float(a) for a in d.get("axis", (0, 0, 1))),
                   order=int(d.get("order", 1)))

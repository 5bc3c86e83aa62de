"""Typed batch records passed from the DataModules to the LightningModules."""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

__all__ = ["PairBatch", "collate_pairs", "object_support", "SYMMETRY_KIND_CODES"]

def object_support(images: torch.Tensor) -> torch.Tensor:
    """(..., 3, H, W) images over black -> (..., 1, H, W) float {0, 1}: the non-black pixels
    (the object, in an image composited over black as every batch image is)."""
    return (images.amax(dim=-3, keepdim=True) > 0).float()


#: Integer codes of ``Symmetry.kind`` in batched tensors.
SYMMETRY_KIND_CODES = {"none": 0, "continuous": 1, "discrete": 2}


@dataclass
class PairBatch:
    """A batch of (reference, query) pairs of views of the same object.

    Images are RGB in [0, 1] composited over a black background; masks are the alpha channel.
    Rotations are object-to-camera (OpenCV), ``R_query_ref = R_query @ R_ref.T``.
    Latents are present when the DataModule serves cached encoder latents.
    """

    ref_image: torch.Tensor | None  # (B, 3, H, W) float in [0, 1]
    query_image: torch.Tensor | None  # (B, 3, H, W)
    ref_mask: torch.Tensor | None  # (B, 1, H, W) float {0, 1}
    query_mask: torch.Tensor | None  # (B, 1, H, W)
    R_ref: torch.Tensor  # (B, 3, 3) object -> reference camera
    R_query: torch.Tensor  # (B, 3, 3) object -> query camera
    R_query_ref: torch.Tensor  # (B, 3, 3)
    category_idx: torch.Tensor  # (B,) long, index into the DataModule's category list
    object_idx: torch.Tensor  # (B,) long, index of the object in its split's metadata
    view_idx: torch.Tensor  # (B, 2) long, (ref view, query view)
    symmetry_kind: torch.Tensor  # (B,) long, SYMMETRY_KIND_CODES
    symmetry_axis: torch.Tensor  # (B, 3) object frame
    symmetry_order: torch.Tensor  # (B,) long
    ref_latent: torch.Tensor | None = None  # (B, c, h, w)
    query_latent: torch.Tensor | None = None  # (B, c, h, w)
    # (B, c, h, w) the latents of the reference / query flipped left-right, served when an
    # elevation head read with the mirror average needs them (nope_pl.models.elevation.ElevationConfig)
    ref_latent_mirror: torch.Tensor | None = None
    query_latent_mirror: torch.Tensor | None = None

    def __len__(self) -> int:
        return self.R_ref.shape[0]

    def to(self, device: torch.device | str) -> PairBatch:
        return PairBatch(
            **{
                f.name: (v.to(device) if isinstance(v, torch.Tensor) else v)
                for f in fields(self)
                for v in [getattr(self, f.name)]
            }
        )


def collate_pairs(samples: list[PairBatch]) -> PairBatch:
    """Stack single-pair records (each field without the batch dimension) into a batch."""
    out = {}
    for f in fields(PairBatch):
        values = [getattr(s, f.name) for s in samples]
        if any(v is None for v in values):
            if not all(v is None for v in values):
                raise ValueError(f"field {f.name!r} is missing in some samples of the batch")
            out[f.name] = None
        else:
            out[f.name] = torch.stack(values)
    return PairBatch(**out)

"""CAD templates: the setting of the paper's T-LESS comparison, with the object's mesh known.

Instead of predicting template latents from a reference with the U-Net, the object's mesh is
rendered at every template pose and the renders are ENCODED with the same frozen encoder
(:meth:`nope_pl.retrieval.TemplateBank.from_latents`). A query is then matched against true
views of the object: an upper bound for NOPE, and the way to place a query in the object's own
frame. The candidates are ABSOLUTE rotations ``R_query`` (object -> query camera); relative
ones follow from a reference pose, known or estimated the same way from the reference image.

Template renders go through exactly the query's preparation (:func:`prepare_image`: box of the
silhouette, square crop with the margin, resize), so templates and queries are framed alike
whatever the camera distance of the query photo.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import torch
from torch import Tensor

from nope_pl.geometry import template_poses, viewpoint_directions
from nope_pl.geometry.viewpoints import Hemisphere
from nope_pl.inference.images import (
    DEFAULT_MARGIN,
    ImageFiles,
    InputError,
    PreparedImage,
    prepare_image,
)
from nope_pl.inference.result import PoseResult
from nope_pl.retrieval import TemplateBank, match

__all__ = [
    "CadPoseEstimator",
    "CadTemplates",
    "ImageEncoder",
    "PixelEncoder",
    "load_mesh",
    "render_cad_templates",
]

#: Template renders are drawn at this multiple of the model's input size, then cropped.
RENDER_OVERSAMPLING = 2


class ImageEncoder(Protocol):
    """``encode(images (B, 3, S, S) in [0, 1]) -> (B, c, h, w)`` latents (FrozenEncoder is one)."""

    def encode(self, images: Tensor) -> Tensor: ...


class PixelEncoder:
    """Downsampled pixels as "latents": a baseline encoder with nothing learned.

    ``encode`` average-pools the image by ``factor`` (a 64 px image gives a 3 x 16 x 16 map,
    the embedded encoder's latent size). Useful to check the CAD-template path without any
    trained weights; it has no invariance to lighting or texture.
    """

    def __init__(self, factor: int = 4) -> None:
        self.factor = factor

    def encode(self, images: Tensor) -> Tensor:
        """(B, 3, S, S) in [0, 1] -> (B, 3, S / factor, S / factor)."""
        return torch.nn.functional.avg_pool2d(images.float(), self.factor)


def load_mesh(path: str | Path, name: str = "--mesh", up_axis: str = "z"):
    """A mesh file (any format trimesh reads) -> normalised, coloured ``trimesh.Trimesh``.

    Normalised like the dataset's objects (:func:`nope_pl.render.load_mesh_file`: bounding-box
    centre at the origin, diagonal 1, ``up_axis`` of the file turned to +z), so the benchmark
    camera frames it. Errors name the argument ``name`` and the file.
    """
    from nope_pl.render import load_mesh_file

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{name} {path}: file not found")
    try:
        return load_mesh_file(path, up_axis)
    except Exception as e:  # trimesh raises many kinds on a broken file
        raise InputError(f"{name} {path}: not a usable mesh ({e})") from e


def render_views(
    mesh,
    T_cam_obj: Tensor,
    image_size: int,
    margin: float | None = DEFAULT_MARGIN,
    render_size: int | None = None,
) -> list[PreparedImage]:
    """Render ``mesh`` at poses (N, 4, 4) with the benchmark camera, prepared like a query.

    Each render (at ``render_size``, default :data:`RENDER_OVERSAMPLING` x ``image_size``) is
    cropped around its silhouette and resized to ``image_size`` by :func:`prepare_image`.
    """
    from nope_pl.render import Renderer, default_intrinsics

    render_size = render_size or RENDER_OVERSAMPLING * image_size
    K = default_intrinsics(render_size)
    with Renderer(render_size) as renderer:
        rgba = renderer.render(mesh, T_cam_obj.double(), K).rgba  # (N, H, W, 4) uint8
    rgba = rgba[None] if rgba.ndim == 3 else rgba
    return [
        prepare_image(view, image_size, margin=margin, name=f"render {i}")
        for i, view in enumerate(rgba)
    ]


def render_at_rotation(
    mesh, R_cam_obj: Tensor, image_size: int, margin: float | None = DEFAULT_MARGIN
) -> PreparedImage:
    """One view of ``mesh`` with rotation (3, 3) at the benchmark distance, prepared."""
    from nope_pl.render import default_camera_distance

    T = torch.eye(4, dtype=torch.float64)
    T[:3, :3] = R_cam_obj.double()
    T[2, 3] = default_camera_distance()
    return render_views(mesh, T[None], image_size, margin)[0]


@dataclass
class CadTemplates:
    """Encoded renders of an object at every template pose."""

    bank: TemplateBank  # B = 1; R_templates are absolute R_cam_obj of the template cameras
    directions: Tensor  # (N, 3) template camera directions, object frame
    images: Tensor  # (N, 3, S, S) the prepared renders (for figures)
    level: int
    hemisphere: Hemisphere


@torch.no_grad()
def render_cad_templates(
    mesh,
    encoder: ImageEncoder,
    image_size: int,
    level: int = 2,
    hemisphere: Hemisphere = "upper",
    margin: float | None = DEFAULT_MARGIN,
    batch_size: int = 64,
    device: str | torch.device = "cpu",
) -> CadTemplates:
    """Render ``mesh`` at the icosphere template cameras and encode the renders.

    Args:
        mesh: a normalised, coloured ``trimesh.Trimesh`` (:func:`load_mesh`,
            ``CATEGORIES[name].generate(seed).mesh``).
        encoder: anything with ``encode(images) -> latents`` (e.g. ``FrozenEncoder``).
        image_size: the encoder's input size.
        level, hemisphere: the template grid (:func:`nope_pl.geometry.template_poses`).
        margin: crop margin, the same as the queries'.
        batch_size: renders per ``encode`` call.
    """
    from nope_pl.render import default_camera_distance

    T = template_poses(level, hemisphere, distance=default_camera_distance(), dtype=torch.float64)
    views = render_views(mesh, T, image_size, margin)
    images = torch.stack([v.image for v in views])  # (N, 3, S, S)
    latents = torch.cat(
        [
            encoder.encode(images[i : i + batch_size].to(device)).float().cpu()
            for i in range(0, len(images), batch_size)
        ]
    )  # (N, c, h, w)
    directions = viewpoint_directions(level, hemisphere)
    bank = TemplateBank.from_latents(latents, T[:, :3, :3].float(), directions)
    return CadTemplates(bank, directions, images, level, hemisphere)


class CadPoseEstimator(ImageFiles):
    """Absolute pose of a query by matching it with encoded renders of the object's mesh.

    Args:
        encoder: the frozen encoder (``FrozenEncoder("embedded")`` or a NOPE model's encoder).
        mesh: the object's mesh (normalised, see :func:`load_mesh`).
        image_size: the encoder's input size.
        level, hemisphere: template grid; ``"upper"`` matches the benchmark cameras.
        k, temperature, margin, device: as for :class:`~nope_pl.inference.nope.NopePoseEstimator`.
    """

    def __init__(
        self,
        encoder: ImageEncoder,
        mesh,
        image_size: int,
        level: int = 2,
        hemisphere: Hemisphere = "upper",
        k: int = 5,
        temperature: float | str = "auto",
        margin: float | None = DEFAULT_MARGIN,
        device: str | torch.device = "cpu",
    ) -> None:
        self.encoder, self.mesh = encoder, mesh
        self.image_size, self.level, self.hemisphere = int(image_size), level, hemisphere
        self.k, self.temperature, self.margin = k, temperature, margin
        self.device = torch.device(device)
        self._templates: CadTemplates | None = None

    @property
    def templates(self) -> CadTemplates:
        """The encoded template renders (rendered on first use)."""
        if self._templates is None:
            self._templates = render_cad_templates(
                self.mesh,
                self.encoder,
                self.image_size,
                self.level,
                self.hemisphere,
                self.margin,
                device=self.device,
            )
        return self._templates

    def render(self, R_cam_obj: Tensor) -> PreparedImage:
        """The object seen with rotation ``R_cam_obj`` (3, 3), prepared like a query."""
        return render_at_rotation(self.mesh, R_cam_obj, self.image_size, self.margin)

    @torch.no_grad()
    def estimate(
        self,
        query: PreparedImage | Tensor,
        R_ref: Tensor | None = None,
        reference: PreparedImage | Tensor | None = None,
    ) -> PoseResult:
        """Absolute rotation of the query; relative to a reference when its pose is available.

        Args:
            query: the prepared query (or a (3, S, S) tensor).
            R_ref: (3, 3) KNOWN object -> reference camera rotation.
            reference: a reference image whose pose is ESTIMATED by the same matching when
                ``R_ref`` is not given (``ref_pose_source="estimated"``).
        """
        t = self.templates
        images = [query]
        if R_ref is None and reference is not None:
            images.append(reference)
        batch = torch.stack([x.image if isinstance(x, PreparedImage) else x for x in images])
        result = match(
            self.encoder.encode(batch.to(self.device)),
            t.bank,
            k=self.k,
            temperature=self.temperature,
        )
        source = "none"
        if R_ref is not None:
            R_ref, source = R_ref.float(), "known"
        elif reference is not None:
            R_ref, source = result.R_pred[1].float(), "estimated"
        return PoseResult.from_match(
            result,
            0,
            mode="cad",
            template_setting="cad",
            template_level=self.level,
            frame="absolute",
            candidates=t.bank.R_templates[0],
            directions=t.directions,
            R_ref=R_ref,
            ref_pose_source=source,
        )

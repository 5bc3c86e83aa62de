"""Camera elevation from one image latent: what NOPE needs when nothing is known of the reference.

Without the reference camera's elevation, NOPE's templates must cover the whole sphere and many
top-1 answers put the query camera below the object (docs/results.md). The elevation is
visible in the image (how much of the top one sees, the perspective of the base), so a small
head on the frozen encoder's latent can read it. It depends on the encoder only, never on the
U-Net, so one head serves every NOPE checkpoint built on that encoder.

The head classifies the elevation into bins over [0, 90] degrees (the benchmark's upper
hemisphere), trained with Gaussian soft targets; the estimate is the mean of the predicted
distribution and its uncertainty the standard deviation.

Several heads trained on different data can be read together (:class:`ElevationEnsemble`: their
predicted distributions averaged), one file like a single head.

Files: ``<name>.safetensors`` (float16 weights) and ``<name>.json`` (architecture, the
encoder's fingerprint, the training data and measured error), written by :func:`save_head` and
read weights-only by :func:`load_head`; an ensemble's JSON lists each member's architecture.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import torch
from torch import Tensor, nn

from nope_pl.errors import CheckpointError
from nope_pl.geometry.conventions import spherical_from_direction

__all__ = [
    "SHIPPED_HEADS",
    "ElevationConfig",
    "ElevationEnsemble",
    "ElevationEstimate",
    "ElevationHead",
    "load_head",
    "resolve_head_path",
    "save_head",
]

#: heads shipped in nope_pl/assets/elevation/, by name (recipe configs in configs/elevation/)
SHIPPED_HEADS = {"protocol": "nope_small_kl_protocol", "general": "nope_small_kl_general"}


def resolve_head_path(name_or_path: str | Path) -> Path:
    """A shipped head's name (``protocol``) or a file path -> the path without suffix."""
    if str(name_or_path) in SHIPPED_HEADS:
        return Path(__file__).parents[1] / "assets" / "elevation" / SHIPPED_HEADS[str(name_or_path)]
    return Path(name_or_path).with_suffix("")


@dataclass
class ElevationConfig:
    """The head's architecture and how it is read.

    ``mirror_average``: the estimate is read from the view AND its left-right flip (an exact
    view of the mirrored object at the same elevation), averaging the two predicted
    distributions; training is unchanged. Callers then pass the flipped image's latent to
    :meth:`ElevationHead.estimate` (measured: docs/results.md, "Reading the head with the mirror").
    """

    latent_channels: int = 4
    width: int = 64
    bins: int = 18  # over [0, 90] degrees: 5-degree bins
    max_deg: float = 90.0
    target_sigma_deg: float = 5.0  # soft-target width
    mirror_average: bool = False


@dataclass
class ElevationEstimate:
    """Per image: the elevation estimate and its uncertainty, degrees."""

    elevation_deg: Tensor  # (B,) mean of the predicted distribution
    std_deg: Tensor  # (B,) its standard deviation
    prob: Tensor  # (B, bins)

    @property
    def polar_deg(self) -> Tensor:
        """90 - elevation: the camera's polar angle from the object's up axis."""
        return 90.0 - self.elevation_deg

    def hypotheses(self, std_scale: float = 1.0) -> tuple[Tensor, Tensor]:
        """Three elevations that stand for the estimate's uncertainty, and their log weights.

        The 3-point Gauss-Hermite rule of a normal distribution with the estimate's mean and
        standard deviation: ``mean`` and ``mean -/+ sqrt(3) std`` with weights 2/3, 1/6, 1/6
        (exact for polynomials up to degree 5), clamped to the head's range [0, 90] degrees.
        ``std_scale`` widens the stated standard deviation (a head is overconfident on
        categories it never saw: scripts/elevation/category_cv.py measures by how much).

        Returns:
            elevation_deg (B, 3) (mean first), log_weight (3,).
        """
        offsets = torch.tensor([0.0, -3.0 ** 0.5, 3.0 ** 0.5], dtype=self.elevation_deg.dtype,
                               device=self.elevation_deg.device)
        if not std_scale > 0:
            raise ValueError(f"std_scale {std_scale}: must be positive")
        std = self.std_deg[:, None] * std_scale
        elevations = (self.elevation_deg[:, None] + offsets * std).clamp(0.0, 90.0)
        weights = torch.tensor([2 / 3, 1 / 6, 1 / 6], dtype=elevations.dtype, device=elevations.device)
        return elevations, weights.log()

    def log_density(self, elevation_deg: Tensor, std_scale: float = 1.0) -> Tensor:
        """(B, N) log density, up to a constant per image, of elevations (N,) or (B, N) under
        each image's estimate read as a normal (its mean, its std times ``std_scale``).

        What template matching adds for the QUERY's estimate with nothing known
        (``query_elevation_prior``): template ``j`` puts the query camera at the elevation of
        its direction, so ``log_density(elevation of the directions)`` is a log prior over the
        templates (:meth:`template_log_prior`, :func:`nope_pl.retrieval.matching.match`).
        """
        if not std_scale > 0:
            raise ValueError(f"std_scale {std_scale}: must be positive")
        elevation_deg = elevation_deg.to(self.elevation_deg)
        if elevation_deg.dim() == 2 and elevation_deg.shape[0] != self.elevation_deg.shape[0]:
            raise ValueError(f"elevations {tuple(elevation_deg.shape)} for "
                             f"{self.elevation_deg.shape[0]} estimates: give (N,) or (B, N)")
        std = (self.std_deg * std_scale).clamp_min(1e-3)[:, None]
        return -0.5 * ((elevation_deg - self.elevation_deg[:, None]) / std) ** 2

    def template_log_prior(self, directions: Tensor, std_scale: float = 1.0) -> Tensor:
        """(B, N) log prior over templates whose camera directions (N, 3) or (B, N, 3), in a
        frame with +z up, put the camera at their elevation: :meth:`log_density` of it."""
        polar = spherical_from_direction(directions.float())[1]
        return self.log_density(90.0 - torch.rad2deg(polar), std_scale)


def _block(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1),
        nn.GroupNorm(8, c_out),
        nn.SiLU(),
    )


class ElevationHead(nn.Module):
    """``(B, c, h, w)`` latent -> logits over elevation bins (B, bins)."""

    def __init__(self, config: ElevationConfig | None = None) -> None:
        super().__init__()
        self.config = config or ElevationConfig()
        c, w = self.config.latent_channels, self.config.width
        self.features = nn.Sequential(
            _block(c, w, 1), _block(w, w, 2), _block(w, 2 * w, 2), _block(2 * w, 2 * w, 1),
            nn.AdaptiveAvgPool2d(1), nn.Flatten(),
        )
        self.classifier = nn.Linear(2 * w, self.config.bins)
        step = self.config.max_deg / self.config.bins
        self.register_buffer("centres_deg", torch.arange(self.config.bins) * step + step / 2,
                             persistent=False)

    def forward(self, latent: Tensor) -> Tensor:
        return self.classifier(self.features(latent))

    def soft_targets(self, elevation_deg: Tensor) -> Tensor:
        """(B,) true elevations -> (B, bins) Gaussian soft labels."""
        d = self.centres_deg[None] - elevation_deg.clamp(0, self.config.max_deg)[:, None]
        w = torch.exp(-0.5 * (d / self.config.target_sigma_deg) ** 2)
        return w / w.sum(-1, keepdim=True)

    def loss(self, latent: Tensor, elevation_deg: Tensor) -> Tensor:
        logp = torch.log_softmax(self(latent).float(), -1)
        return -(self.soft_targets(elevation_deg) * logp).sum(-1).mean()

    @torch.no_grad()
    def probabilities(self, latent: Tensor) -> Tensor:
        """(B, c, h, w) latents -> (B, bins) the predicted distribution of ONE view each."""
        return torch.softmax(self(latent).float(), -1)

    @torch.no_grad()
    def estimate(self, latent: Tensor, mirror_latent: Tensor | None = None) -> ElevationEstimate:
        """The estimate for each image, as this head is read.

        Args:
            latent: (B, c, h, w) the images' latents.
            mirror_latent: (B, c, h, w) the latents of the same images flipped left-right; the
                two distributions are then averaged. Required when ``config.mirror_average``.
        """
        if mirror_latent is None:
            if self.config.mirror_average:
                raise ValueError("this elevation head is read with the mirror average: give "
                                 "mirror_latent, the latents of the images flipped left-right")
            return self.estimate_from_prob(self.probabilities(latent))
        if mirror_latent.shape != latent.shape:
            raise ValueError(f"mirror_latent {tuple(mirror_latent.shape)}: expected the shape of "
                             f"latent {tuple(latent.shape)}")
        return self.estimate_from_prob((self.probabilities(latent) + self.probabilities(mirror_latent)) / 2)

    def estimate_from_prob(self, prob: Tensor) -> ElevationEstimate:
        """(B, bins) a distribution over the bins -> its mean and standard deviation."""
        mean = (prob * self.centres_deg).sum(-1)
        std = ((prob * (self.centres_deg[None] - mean[:, None]) ** 2).sum(-1)).sqrt()
        return ElevationEstimate(mean, std, prob)


class ElevationEnsemble(nn.Module):
    """Several :class:`ElevationHead` read as one: the mean of their predicted distributions.

    Each member is read as it is trained to be (the view, or the view and its mirror when
    ``mirror_average``); the members must share the bins and the way they are read, so that
    ``config`` (the first member's) describes all of them. The ensemble's standard deviation
    is that of the averaged distribution: it widens where the members disagree.
    """

    def __init__(self, members: list[ElevationHead]) -> None:
        super().__init__()
        if not members:
            raise ValueError("an elevation ensemble needs at least one member head")
        first = members[0].config
        for i, m in enumerate(members[1:], 1):
            c = m.config
            if (c.bins, c.max_deg, c.mirror_average) != (first.bins, first.max_deg, first.mirror_average):
                raise ValueError(f"ensemble member {i}: bins {c.bins}, max_deg {c.max_deg}, mirror_average "
                                 f"{c.mirror_average}; member 0 has {first.bins}, {first.max_deg}, "
                                 f"{first.mirror_average}: members must share them")
        self.members = nn.ModuleList(members)

    @property
    def config(self) -> ElevationConfig:
        return self.members[0].config

    @torch.no_grad()
    def probabilities(self, latent: Tensor) -> Tensor:
        """(B, c, h, w) latents -> (B, bins): the members' distributions of ONE view, averaged."""
        return torch.stack([m.probabilities(latent) for m in self.members]).mean(0)

    @torch.no_grad()
    def estimate(self, latent: Tensor, mirror_latent: Tensor | None = None) -> ElevationEstimate:
        """As :meth:`ElevationHead.estimate`, each member's distribution averaged."""
        probs = [m.estimate(latent, mirror_latent).prob for m in self.members]
        return self.estimate_from_prob(torch.stack(probs).mean(0))

    def estimate_from_prob(self, prob: Tensor) -> ElevationEstimate:
        return self.members[0].estimate_from_prob(prob)


def save_head(head: ElevationHead | ElevationEnsemble, path: str | Path, encoder_fingerprint: str,
              info: dict) -> Path:
    """``path``.safetensors (float16) + ``path``.json (config, encoder fingerprint, ``info``);
    an ensemble's JSON also lists its members' configs (``members``)."""
    from safetensors.torch import save_file

    from nope_pl.atomic import atomic_path, atomic_write_json

    path = Path(path).with_suffix("")
    weights = {k: v.detach().to(torch.float16).contiguous() for k, v in head.state_dict().items()}
    with atomic_path(path.with_suffix(".safetensors")) as tmp:
        save_file(weights, str(tmp))
    members = ({"members": [asdict(m.config) for m in head.members]}
               if isinstance(head, ElevationEnsemble) else {})
    atomic_write_json(path.with_suffix(".json"), {
        "config": asdict(head.config), **members, "encoder_fingerprint": encoder_fingerprint, **info,
    })
    return path.with_suffix(".safetensors")


def load_head(path: str | Path, encoder_fingerprint: str | None = None
              ) -> tuple[ElevationHead | ElevationEnsemble, dict]:
    """The head (or ensemble) and its metadata; a clear error if the encoder it was trained on
    differs."""
    from safetensors.torch import load_file

    path = resolve_head_path(path)
    weights, meta_path = path.with_suffix(".safetensors"), path.with_suffix(".json")
    if not weights.is_file() or not meta_path.is_file():
        raise CheckpointError(f"elevation head {path}: expected {weights.name} and {meta_path.name}")
    meta = json.loads(meta_path.read_text())
    if encoder_fingerprint is not None and meta.get("encoder_fingerprint") != encoder_fingerprint:
        raise CheckpointError(
            f"elevation head {path}: trained on encoder {meta.get('encoder_fingerprint')!r}, "
            f"this model's encoder is {encoder_fingerprint!r}"
        )
    if "members" in meta:
        head = ElevationEnsemble([ElevationHead(ElevationConfig(**c)) for c in meta["members"]])
    else:
        head = ElevationHead(ElevationConfig(**meta["config"]))
    state = {k: v.float() for k, v in load_file(str(weights)).items()}
    try:
        head.load_state_dict(state)
    except RuntimeError as e:
        raise CheckpointError(f"elevation head {weights}: its weights do not fit the architecture "
                              f"{meta_path.name} describes: {e}") from e
    return head.eval(), meta

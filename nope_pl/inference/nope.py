"""NOPE on a user's images: templates predicted from one reference, matched with a query.

The reference of a user's photo has no known pose, so by default the templates are placed from
the reference camera alone (:func:`nope_pl.retrieval.reference_frame_templates`): the full
icosphere of viewing directions, upright w.r.t. the reference image. Knowing the reference's
elevation (``ref_polar_deg = 90 - elevation``) restores the benchmark's upper hemisphere; knowing
its full pose (a dataset record) gives the benchmark templates themselves.

Typical use::

    est = NopePoseEstimator.from_checkpoint()             # the shipped nope_general
    est = NopePoseEstimator.from_checkpoint("best.ckpt")  # or your own checkpoint
    ref = est.load("ref.png")                      # RGBA; or mask_path= / bbox=
    bank = est.reference_bank(ref)                 # the U-Net runs once per reference
    result = est.match(bank, est.load("query.png"))
    result.R_query_ref                             # (3, 3), reference camera -> query camera
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor

from nope_pl.data.exposure import match_exposure
from nope_pl.geometry import assumed_reference_rotation
from nope_pl.inference.checkpoint import read_checkpoint
from nope_pl.inference.images import DEFAULT_MARGIN, ImageFiles, InputError, PreparedImage
from nope_pl.inference.result import PoseResult, RefPoseSource
from nope_pl.retrieval import (
    TemplateBank,
    build_template_bank,
    match,
    resolve_template_setting,
    templates_for,
)
from nope_pl.retrieval.two_way import (
    DEFAULT_MIRROR_PAIR,
    DEFAULT_TWO_WAY,
    check_two_way,
    rescore_two_way,
)
from nope_pl.runtime import bank_torch_dtype, check_bank_dtype, preferred_bank_dtype

__all__ = ["ESTIMATED_SETTINGS", "NOTHING_KNOWN_SETTING", "NopePoseEstimator", "ReferenceBank"]

#: the template settings that estimate the reference elevation from the reference image: the
#: hint templates at the head's mean, or at three hypotheses spanning its uncertainty, scored
#: jointly (:func:`nope_pl.retrieval.estimate.match_pairs_marginal`)
ESTIMATED_SETTINGS = ("reference_frame_estimated", "reference_frame_marginal")
#: what is done when nothing is known of the reference (docs/results.md, "Nothing known of the
#: reference", gives the measurements and the rules that chose it: the marginal, read with the
#: query's elevation, since 2026-12-17)
NOTHING_KNOWN_SETTING = "reference_frame_marginal"
#: when the query's own estimated elevation weighs the templates (``query_elevation``): ``auto``
#: whenever the templates stand on a reference elevation, estimated or given, and a head is
#: loaded (docs/results.md gives the rules that chose it), ``off`` never
QUERY_ELEVATION_CHOICES = ("auto", "off")


@dataclass
class ReferenceBank:
    """Template latents predicted from one reference image, with how they were placed."""

    bank: TemplateBank  # B = 1; R_templates are candidate R_query_ref
    directions: Tensor  # (N, 3) template camera directions, object frame
    #: benchmark | reference_frame | reference_frame_hint | reference_frame_estimated |
    #: reference_frame_marginal
    template_setting: str
    R_ref: Tensor  # (3, 3) known or assumed object -> reference camera
    ref_pose_source: RefPoseSource  # "known" or "assumed"
    reference: PreparedImage | None = None
    #: (1, c, h, w) the reference's latent (the two-way scoring predicts it back from the query)
    ref_latent: Tensor | None = None
    #: (1, c, h, w) the latent of the reference flipped left-right (read by ``mirror_pair``),
    #: None without it
    ref_latent_mirror: Tensor | None = None
    #: how the reference elevation was obtained: {"source": known | given | estimated | none,
    #: "elevation_deg", "std_deg" (estimated only), "head" (estimated only)}
    ref_elevation: dict | None = None
    #: reference_frame_marginal: one bank per elevation hypothesis (the first is ``bank``, at
    #: the estimate's mean) and their log prior weights (H,); their elevations are listed in
    #: ``ref_elevation["hypotheses"]``
    hypotheses: list[TemplateBank] | None = None
    hypothesis_log_weight: Tensor | None = None

    @property
    def hypothesis_elevation_deg(self) -> list[float] | None:
        """reference_frame_marginal: each hypothesis's elevation (degrees), bank order."""
        if self.hypotheses is None:
            return None
        return [h["elevation_deg"] for h in self.ref_elevation["hypotheses"]]


class NopePoseEstimator(ImageFiles):
    """A trained NOPE model wired for single-image inference.

    Args:
        model: a :class:`~nope_pl.lit.nope.NopeModule` (its ``encoder`` and ``unet`` are used).
        image_size: square input size the model was trained on.
        level: icosphere level of the templates (2: 642 full-sphere / 337 upper-hemisphere).
        k: number of top candidates reported.
        temperature: softmax temperature; None uses the model's (``"auto"`` if it has none).
        margin: crop margin (:func:`nope_pl.inference.images.square_crop_box`).
        device: where the model runs.
        elevation_head: estimates the reference elevation when nothing is known of it
            (:mod:`nope_pl.models.elevation`): ``"auto"`` (the head the model names, e.g. a
            shipped model's pairing, else the shipped head made for the model's encoder, if
            there is one), a shipped head's name, a file, or None.
        bank_dtype: precision of the template bank: ``"auto"`` (bfloat16 where the CPU or GPU
            computes it natively, else float32: :func:`nope_pl.runtime.preferred_bank_dtype`),
            ``"float32"``, ``"bfloat16"`` or ``"float16"``; :attr:`bank_dtype` says which is used.
        exposure_match: bring each query's object to its reference's median brightness before
            encoding (:func:`nope_pl.data.exposure.match_exposure`); the gain applied is
            reported as ``exposure_gain``.
        query_elevation: weigh the templates by the query's elevation estimated by the same head
            (each template puts the query camera at its direction's elevation;
            :meth:`~nope_pl.models.elevation.ElevationEstimate.log_density`): ``auto`` when the
            reference elevation was estimated or given (not with a known pose or the full-sphere
            templates), ``off`` never (:data:`QUERY_ELEVATION_CHOICES`). Reported as
            ``query_elevation`` in the result.
        two_way: re-score the forward top-``two_way`` templates by the reference predicted back
            from the query (:mod:`nope_pl.retrieval.two_way`; ``two_way`` more U-Net passes
            per query; default :data:`~nope_pl.retrieval.two_way.DEFAULT_TWO_WAY`); 0 off.
            Reported as ``two_way`` in the result.
        mirror_pair: the ``two_way`` candidates are also read on the pair flipped left-right,
            forward and backward (:func:`~nope_pl.retrieval.two_way.mirrored_distances`; 2 x
            ``two_way`` more U-Net passes per query; default
            :data:`~nope_pl.retrieval.two_way.DEFAULT_MIRROR_PAIR`). Reported as
            ``mirror_pair`` in the result.
    """

    def __init__(
        self,
        model,
        image_size: int,
        level: int = 2,
        k: int = 5,
        temperature: float | str | None = None,
        margin: float | None = DEFAULT_MARGIN,
        device: str | torch.device = "cpu",
        elevation_head: str | None = "auto",
        bank_dtype: str = "auto",
        exposure_match: bool = False,
        query_elevation: str = "auto",
        two_way: int = DEFAULT_TWO_WAY,
        mirror_pair: bool = DEFAULT_MIRROR_PAIR,
    ) -> None:
        self.device = torch.device(device)
        try:
            check_bank_dtype(bank_dtype, "--bank-dtype")
        except ValueError as e:
            raise InputError(str(e)) from None
        if bank_dtype == "auto":
            bank_dtype = preferred_bank_dtype(self.device)
        #: the template-bank precision in use (``float32``, ``bfloat16`` or ``float16``)
        self.bank_dtype = bank_dtype
        self.model = model.to(self.device).eval()
        if elevation_head == "auto" and getattr(model, "elevation_head_source", None):
            elevation_head = model.elevation_head_source  # the head the model is paired with
        self.elevation_head, self.elevation_head_name = _load_elevation_head(
            elevation_head, model.encoder.fingerprint)
        if self.elevation_head is not None:
            self.elevation_head.to(self.device)
        self.image_size = int(image_size)
        self.level, self.k, self.margin = level, k, margin
        if temperature is None:
            temperature = getattr(model, "temperature", None) or "auto"
        self.temperature = temperature
        self.exposure_match = exposure_match
        if query_elevation not in QUERY_ELEVATION_CHOICES:
            raise InputError(f"--query-elevation {query_elevation!r}: one of {', '.join(QUERY_ELEVATION_CHOICES)}")
        self.query_elevation = query_elevation
        try:
            self.two_way = check_two_way(two_way, "--two-way")
        except ValueError as e:
            raise InputError(str(e)) from None
        self.mirror_pair = bool(mirror_pair)

    @property
    def reads_mirrored_pair(self) -> bool:
        """Whether the candidates are read on the pair flipped left-right too."""
        return bool(self.two_way and self.mirror_pair)

    @classmethod
    def from_checkpoint(
        cls,
        ckpt_path: str | Path | None = None,
        image_size: int | None = None,
        device: str | torch.device = "cpu",
        encoder: str | None = None,
        names: dict[str, str] | None = None,
        **kwargs,
    ) -> NopePoseEstimator:
        """Load a ``NopeModule`` checkpoint; ``image_size`` defaults to the training one.

        Errors name ``ckpt_path``, ``image_size`` and ``encoder``, or what ``names`` maps them
        to (the ``pose`` command passes its flags).

        ``ckpt_path``: a checkpoint file or a shipped model's name (``nope_protocol``); None
        is the shipped default, ``nope_general`` (no training needed).

        Args:
            encoder: override the encoder source stored in the checkpoint (e.g. ``"embedded"``
                or a directory) when the original path no longer exists; the weights come from
                the checkpoint either way.
        """
        from nope_pl.inference.shipped import DEFAULT_MODEL
        from nope_pl.lit.nope import NopeModule

        ckpt_path = DEFAULT_MODEL if ckpt_path is None else ckpt_path
        n = {"ckpt_path": "ckpt_path", "image_size": "image_size", "encoder": "encoder", **(names or {})}
        ckpt = read_checkpoint(ckpt_path, n["ckpt_path"])  # weights only: no code runs from the file
        if image_size is None:
            image_size = ckpt.image_size
        if image_size is None:
            raise InputError(
                f"{n['ckpt_path']} {ckpt_path}: the checkpoint does not record the training image size "
                f"(no PairDataModule hyper-parameters); give {n['image_size']}"
            )
        overrides = {"encoder": encoder} if encoder is not None else {}
        try:
            model = ckpt.build(NopeModule, **overrides)
        except FileNotFoundError as e:
            raise InputError(
                f"{n['ckpt_path']} {ckpt_path}: {e} (give {n['encoder']} to point at the encoder)"
            ) from e
        return cls(model, image_size, device=device, **kwargs)

    # ---------------------------------------------------------------- inputs
    @torch.no_grad()
    def encode(self, images: Tensor) -> Tensor:
        """(B, 3, S, S) or (3, S, S) images in [0, 1] -> (B, c, h, w) latents."""
        if images.dim() == 3:
            images = images.unsqueeze(0)
        return self.model.encoder.encode(images.to(self.device))

    # ---------------------------------------------------------------- templates
    def reference_bank(
        self,
        reference: PreparedImage,
        R_ref: Tensor | None = None,
        ref_polar_deg: float | None = None,
        estimate_elevation: bool = True,
        estimated_setting: str | None = None,
    ) -> ReferenceBank:
        """Predict the template latents of one reference (the expensive step: once per reference).

        Args:
            reference: the prepared reference image.
            R_ref: (3, 3) object -> reference camera when KNOWN (benchmark templates).
            ref_polar_deg: the reference camera's polar angle (90 - elevation, degrees) when
                only that is known; ignored when ``R_ref`` is given.
            estimate_elevation: with neither given, estimate the elevation from the reference
                image when the estimator has an elevation head; False keeps the full-sphere
                ``reference_frame`` templates.
            estimated_setting: how an estimate is used, one of :data:`ESTIMATED_SETTINGS`:
                ``reference_frame_estimated`` (the hint templates at the estimate's mean) or
                ``reference_frame_marginal`` (three banks, at the mean and mean -/+ sqrt(3)
                std, weights 2/3, 1/6, 1/6; about 3x the bank time); None:
                :data:`NOTHING_KNOWN_SETTING`.
        """
        estimated_setting = estimated_setting or NOTHING_KNOWN_SETTING
        if estimated_setting not in ESTIMATED_SETTINGS:
            raise InputError(f"estimated_setting {estimated_setting!r}: one of {', '.join(ESTIMATED_SETTINGS)}")
        ref_latent = self.encode(reference.image)
        # the reference flipped left-right, encoded once and only if something reads it
        flipped = functools.cache(lambda: self.encode(reference.image.flip(-1)).float())
        polars = None  # the hypotheses' polar angles (reference_frame_marginal)
        if R_ref is not None:
            from nope_pl.geometry import camera_polar_deg

            elevation = {"source": "known", "elevation_deg": 90.0 - float(camera_polar_deg(R_ref))}
        elif ref_polar_deg is not None:
            elevation = {"source": "given", "elevation_deg": 90.0 - float(ref_polar_deg)}
        elif estimate_elevation and self.elevation_head is not None:
            mirrored = self.elevation_head.config.mirror_average
            # a head read with the mirror average also sees the reference flipped left-right
            est = self.elevation_head.estimate(ref_latent.float(), flipped() if mirrored else None)
            ref_polar_deg = round(float(est.polar_deg[0]), 1)
            elevation = {"source": "estimated", "elevation_deg": round(float(est.elevation_deg[0]), 2),
                         "std_deg": round(float(est.std_deg[0]), 2), "head": self.elevation_head_name,
                         "read": "view_and_mirror" if mirrored else "view"}
            if estimated_setting == "reference_frame_marginal":
                elevations, log_weight = est.hypotheses()
                polars = [round(90.0 - float(e), 1) for e in elevations[0]]
                ref_polar_deg = polars[0]  # the mean: the first hypothesis
                elevation["hypotheses"] = [
                    {"elevation_deg": round(90.0 - p, 1), "prior": round(float(w), 4)}
                    for p, w in zip(polars, log_weight.exp().tolist(), strict=True)]
        else:
            elevation = {"source": "none"}
        setting = resolve_template_setting("auto", R_ref is not None, ref_polar_deg is not None)
        if R_ref is not None:
            R_ref = R_ref.float()
            templates, source = templates_for(setting, self.level, R_ref=R_ref), "known"
        else:
            templates = templates_for(setting, self.level, polar_deg=ref_polar_deg)
            R_ref = assumed_reference_rotation(90.0 if ref_polar_deg is None else ref_polar_deg)
            source = "assumed"
        if elevation["source"] == "estimated":
            setting = estimated_setting
        bank = self._bank(ref_latent, templates)
        ref_bank = ReferenceBank(bank, templates.directions, setting, R_ref, source, reference,
                                 ref_latent, flipped() if self.reads_mirrored_pair else None, elevation)
        if polars is not None:
            ref_bank.hypotheses = [bank] + [
                self._bank(ref_latent, templates_for("reference_frame_hint", self.level, polar_deg=p))
                for p in polars[1:]]
            ref_bank.hypothesis_log_weight = log_weight.float().cpu()
        return ref_bank

    def _bank(self, ref_latent: Tensor, templates) -> TemplateBank:
        return build_template_bank(
            self.model.unet,
            ref_latent,
            templates.R_templates.to(self.device),
            templates.directions.to(self.device),
            chunk_size=getattr(self.model, "chunk_size", 1024),
            dtype=bank_torch_dtype(self.bank_dtype),
        )

    def match(self, ref_bank: ReferenceBank, query: PreparedImage | Tensor) -> PoseResult:
        """Match one query (prepared image, or (3, S, S) tensor) against a reference's bank."""
        image = query.image if isinstance(query, PreparedImage) else query
        gain = None
        if self.exposure_match and ref_bank.reference is not None:
            reference = ref_bank.reference
            mask = query.mask if isinstance(query, PreparedImage) else None
            image, gains = match_exposure(image, reference.image, mask, reference.mask)
            gain = float(gains[0])
        latent = self.encode(image)
        flipped = functools.cache(lambda: self.encode(image.flip(-1)).float())  # the query flipped
        log_prior, query_elevation = self._query_prior(ref_bank, flipped, latent)
        if ref_bank.hypotheses is None:
            result = match(latent, ref_bank.bank, k=max(self.k, self.two_way), temperature=self.temperature,
                           log_prior=log_prior)
            result = self._rescore_two_way(ref_bank, latent, flipped, result)
            candidates, R_ref, elevation = ref_bank.bank.R_templates[0], ref_bank.R_ref, ref_bank.ref_elevation
        else:
            result, R_ref, elevation = self._match_marginal(ref_bank, latent, flipped, log_prior)
            candidates = result.R_directions[0]
        pose = PoseResult.from_match(
            result,
            0,
            mode="nope",
            template_setting=ref_bank.template_setting,
            template_level=self.level,
            frame="relative",
            candidates=candidates,
            directions=ref_bank.directions,
            R_ref=R_ref,
            ref_pose_source=ref_bank.ref_pose_source,
        )
        pose.ref_elevation = elevation
        pose.query_elevation = query_elevation
        pose.two_way = self.two_way
        pose.mirror_pair = self.reads_mirrored_pair
        if gain is not None:
            pose.extras["exposure_gain"] = gain  # query pixels x gain (1: unchanged)
        return pose

    def _query_prior(self, ref_bank: ReferenceBank, flipped: Callable[[], Tensor], latent: Tensor):
        """(log prior (1, N) over the templates from the query's estimated elevation, its
        record), or (None, None) where ``query_elevation`` does not apply: ``off``, no head, or
        templates not standing on a reference elevation (a known pose, or none at all).
        ``flipped()``: the query's latent flipped left-right."""
        source = (ref_bank.ref_elevation or {}).get("source")
        if self.query_elevation == "off" or self.elevation_head is None \
                or source not in ("estimated", "given"):
            return None, None
        mirrored = self.elevation_head.config.mirror_average
        est = self.elevation_head.estimate(latent.float(), flipped() if mirrored else None)
        record = {"elevation_deg": round(float(est.elevation_deg[0]), 2),
                  "std_deg": round(float(est.std_deg[0]), 2), "head": self.elevation_head_name,
                  "read": "view_and_mirror" if mirrored else "view"}
        return est.template_log_prior(ref_bank.directions.to(latent.device)), record

    def _rescore_two_way(self, ref_bank: ReferenceBank, latent: Tensor, flipped: Callable[[], Tensor], result):
        """``result`` re-scored backwards (``two_way``; and on the pair flipped left-right,
        ``mirror_pair``: ``flipped()`` the query's flipped latent), else as it is."""
        if not self.two_way:
            return result
        if ref_bank.ref_latent is None:
            raise ValueError("two_way needs the reference latent in the bank (ReferenceBank.ref_latent)")
        mirror = None
        if self.reads_mirrored_pair:
            if ref_bank.ref_latent_mirror is None:
                raise ValueError("mirror_pair needs the flipped reference latent in the bank "
                                 "(ReferenceBank.ref_latent_mirror)")
            mirror = (ref_bank.ref_latent_mirror.to(latent.device), flipped())
        return rescore_two_way(self.model.unet, ref_bank.ref_latent.to(latent.device), latent, result,
                               ref_bank.directions.to(latent.device), self.k,
                               getattr(self.model, "chunk_size", 1024), bank_torch_dtype(self.bank_dtype),
                               mirror=mirror)

    def _match_marginal(self, ref_bank: ReferenceBank, latent: Tensor, flipped: Callable[[], Tensor],
                        log_prior: Tensor | None = None):
        """The query against every elevation hypothesis of ``ref_bank``, the hypothesis summed
        out: (result, the assumed R_ref of the top-1's hypothesis, ``ref_elevation`` with each
        hypothesis's posterior and the elevation behind the top-1)."""
        from nope_pl.retrieval.estimate import ReferenceBanks, match_pairs_marginal

        inverse = torch.zeros(latent.shape[0], dtype=torch.long, device=latent.device)
        result = match_pairs_marginal(
            [ReferenceBanks(bank, inverse) for bank in ref_bank.hypotheses],
            ref_bank.hypothesis_log_weight.to(latent.device), latent, k=max(self.k, self.two_way),
            temperature=self.temperature, log_prior=log_prior)
        result = self._rescore_two_way(ref_bank, latent, flipped, result)
        top1_h = int(result.best_hypothesis[0, result.topk_idx[0, 0]])
        top1_elevation = ref_bank.hypothesis_elevation_deg[top1_h]
        elevation = dict(ref_bank.ref_elevation)
        elevation["hypotheses"] = [
            {**h, "posterior": round(float(p), 4)}
            for h, p in zip(elevation["hypotheses"], result.hypothesis_prob[0].tolist(), strict=True)]
        elevation["top1_elevation_deg"] = top1_elevation  # the hypothesis the answer stands on
        return result, assumed_reference_rotation(90.0 - top1_elevation), elevation

    def estimate(
        self,
        reference: PreparedImage,
        query: PreparedImage,
        R_ref: Tensor | None = None,
        ref_polar_deg: float | None = None,
    ) -> PoseResult:
        """:meth:`reference_bank` then :meth:`match`, for a single pair."""
        return self.match(self.reference_bank(reference, R_ref, ref_polar_deg), query)


def _load_elevation_head(spec: str | None, encoder_fingerprint: str):
    """(head, name) for ``spec`` (see :class:`NopePoseEstimator`); (None, None) for none."""
    from nope_pl.models.elevation import SHIPPED_HEADS, load_head, resolve_head_path

    if spec is None or spec == "none":
        return None, None
    if spec == "auto":
        for name in SHIPPED_HEADS:
            path = resolve_head_path(name)
            if not path.with_suffix(".json").is_file():
                continue
            import json

            if json.loads(path.with_suffix(".json").read_text()).get("encoder_fingerprint") == encoder_fingerprint:
                return load_head(path, encoder_fingerprint)[0], name
        return None, None
    return load_head(spec, encoder_fingerprint)[0], str(spec)

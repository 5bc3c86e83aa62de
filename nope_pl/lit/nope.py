"""NOPE as a LightningModule: frozen encoder + pose-conditioned U-Net, L2 in latent space.

Training: ``|| F(e_ref, R_query_ref) - e_query ||^2`` (mean over latent elements) on pairs of
views of the same training object. Evaluation: template banks predicted from the reference
latent, matched against the query latent (:mod:`nope_pl.retrieval`); wiring of metrics is
inherited from :class:`~nope_pl.lit.base.PoseModule`.
"""

from __future__ import annotations

import inspect
import logging
from dataclasses import asdict
from typing import Literal

import torch
import torch.nn.functional as F

from nope_pl.data.batch import PairBatch
from nope_pl.lit.base import DEFAULT_MONITOR_SPLIT, PoseModule, PosePrediction
from nope_pl.lit.frozen import ReferencesFrozenEncoder
from nope_pl.lit.schedule import total_training_steps, warmup_cosine_scheduler
from nope_pl.models.encoder import FrozenEncoder
from nope_pl.models.unet import PoseConditionedUNet, UNetConfig
from nope_pl.retrieval import TEMPLATE_SETTINGS, TemplateSet, templates_for
from nope_pl.retrieval.estimate import (
    ReferenceBanks,
    build_reference_banks,
    match_pairs,
    match_pairs_marginal,
)
from nope_pl.retrieval.two_way import (
    DEFAULT_MIRROR_PAIR,
    DEFAULT_TWO_WAY,
    check_two_way,
    rescore_two_way,
)
from nope_pl.runtime import bank_torch_dtype, check_bank_dtype, preferred_bank_dtype

__all__ = ["TEST_SETTINGS", "NopeModule", "TestSetting"]

log = logging.getLogger(__name__)

#: what ``test`` can evaluate: the template settings, and the no-hint settings with the
#: elevation estimated from the reference image (its mean; or three hypotheses marginalised)
TEST_SETTINGS = (*TEMPLATE_SETTINGS, "reference_frame_estimated", "reference_frame_marginal")
TestSetting = Literal["benchmark", "reference_frame", "reference_frame_hint",
                      "reference_frame_estimated", "reference_frame_marginal"]
#: the settings that need the elevation head
_ESTIMATED = ("reference_frame_estimated", "reference_frame_marginal")
#: the settings whose templates stand on a reference elevation (given or estimated)
_ON_ELEVATION = ("reference_frame_hint", *_ESTIMATED)
#: the settings whose template directions have the object's up (+z): the object frame itself
#: (``benchmark``: the reference pose is known) or the frame a reference elevation set up; there
#: a template direction's elevation is the query camera's, which the query's estimate can weigh
_QUERY_PRIOR = ("benchmark", *_ON_ELEVATION)


class NopeModule(ReferencesFrozenEncoder, PoseModule):
    """NOPE training and evaluation.

    Args:
        unet: U-Net architecture (see :class:`~nope_pl.models.unet.UNetConfig`).
        encoder: ``"embedded"`` (shipped small KL autoencoder), a local diffusers VAE directory
            or a hub id (e.g. ``stabilityai/sd-vae-ft-mse``; needs a network once).
        encoder_subfolder: subfolder of ``encoder`` holding the VAE (``vae`` for SD pipelines).
        loss: ``l2`` (mean squared error over latent elements, the paper) or ``l1``.
        lr / weight_decay / warmup_steps: AdamW (paper lr 5e-5) with linear warm-up, then
            cosine decay to ``min_lr_ratio * lr`` over the run when ``cosine`` is set.
        val_template_level: icosphere level of the (fast, coarse) validation templates.
        test_template_level: icosphere level for test / predict (2 = 337 upper-hemisphere views).
        test_settings: template sets evaluated by ``test``: ``benchmark`` (placed with the
            reference's true pose, the paper's protocol), ``reference_frame`` (reference pose
            unknown: full sphere upright w.r.t. the reference image) and
            ``reference_frame_hint`` (unknown pose but known reference elevation) and
            ``reference_frame_estimated`` (nothing known: the elevation hint estimated from the
            reference image by ``elevation_head``) and ``reference_frame_marginal`` (the same
            estimate's uncertainty marginalised: hint templates at three elevations,
            :meth:`~nope_pl.models.elevation.ElevationEstimate.hypotheses`, scored jointly by
            :func:`~nope_pl.retrieval.estimate.match_pairs_marginal`).
        elevation_head: the elevation estimator (:mod:`nope_pl.models.elevation`): a shipped
            head's name (``protocol``) or a file; needed by ``reference_frame_estimated``.
        elevation_std_scale: ``reference_frame_marginal`` spreads its three hypotheses over
            the head's standard deviation times this (1: as stated by the head).
        query_elevation_prior: in the settings whose template directions have the object's up
            (``benchmark``, ``reference_frame_hint``, ``reference_frame_estimated``,
            ``reference_frame_marginal``; not the full sphere of ``reference_frame``) the
            elevation head also reads the QUERY, and each template is weighed by the
            density of its query-camera elevation under that estimate (a normal, its std times
            ``query_elevation_std_scale``; :meth:`~nope_pl.models.elevation.ElevationEstimate.log_density`).
            Needs ``elevation_head``; ``reference_frame`` is not affected, nor validation
            (its curves stay comparable). (``benchmark`` is weighed since 2026-12-25; the
            figures before were of the other three settings.)
        temperature: softmax temperature on mean squared latent distances (None: adaptive).
        two_way: re-score each pair's forward top-``two_way`` templates by the reference
            predicted back from the query (:mod:`nope_pl.retrieval.two_way`; ``two_way`` more
            U-Net passes per pair); 0 off. Every setting of ``test`` and ``predict``
            (default :data:`~nope_pl.retrieval.two_way.DEFAULT_TWO_WAY`); validation always
            ranks forward, so the curves of ``fit`` stay comparable between runs (the held-out
            cross-validation reads them). Not a property of the weights: a checkpoint's stored
            value is not read back (:meth:`nope_pl.inference.checkpoint.Checkpoint.build`).
        mirror_pair: the ``two_way`` candidates are also read on the pair flipped left-right,
            forward and backward (:func:`~nope_pl.retrieval.two_way.mirrored_distances`: 2 x
            ``two_way`` more U-Net passes per pair; default
            :data:`~nope_pl.retrieval.two_way.DEFAULT_MIRROR_PAIR`); nothing without
            ``two_way``. Like ``two_way``, not read back from a checkpoint.
        chunk_size: U-Net items per forward pass when predicting template latents.
        bank_dtype: precision of template prediction: float32, float16, bfloat16 or ``auto``
            (bfloat16 where the CPU or GPU the module runs on computes it natively, else float32
            on a CPU and float16 on an older GPU: :func:`nope_pl.runtime.preferred_bank_dtype`,
            chosen at the first bank and logged). float32 by default, so tables are the same
            on every machine.
        use_latent_cache: encode every dataset image once (cached on disk) instead of per step.
        init_weights: start ``fit`` from this model's U-Net weights (a checkpoint file or a
            shipped model's name, e.g. ``nope_protocol``) instead of a random initialisation;
            its architecture must match ``unet``. Ignored when ``fit`` resumes a checkpoint.
    """

    #: options that ``test --ckpt_path`` takes from the config / command line, not the checkpoint
    EVALUATION_HPARAMS = (
        "val_template_level", "test_template_level", "test_settings", "elevation_head",
        "elevation_std_scale", "query_elevation_prior", "query_elevation_std_scale", "temperature",
        "two_way", "mirror_pair", "chunk_size", "bank_dtype", "topk", "thresholds_deg",
    )

    def __init__(
        self,
        unet: UNetConfig | None = None,
        encoder: str = "embedded",
        encoder_subfolder: str | None = None,
        loss: Literal["l2", "l1"] = "l2",
        lr: float = 5e-5,
        weight_decay: float = 0.01,
        warmup_steps: int = 500,
        cosine: bool = False,
        min_lr_ratio: float = 0.1,
        val_template_level: int = 0,
        test_template_level: int = 2,
        test_settings: list[TestSetting] = ["benchmark", "reference_frame_hint", "reference_frame"],  # noqa: B006
        elevation_head: str | None = None,
        elevation_std_scale: float = 1.0,
        query_elevation_prior: bool = False,
        query_elevation_std_scale: float = 1.0,
        temperature: float | None = None,
        two_way: int = DEFAULT_TWO_WAY,
        mirror_pair: bool = DEFAULT_MIRROR_PAIR,
        chunk_size: int = 1024,
        bank_dtype: Literal["float32", "float16", "bfloat16", "auto"] = "float32",
        use_latent_cache: bool = True,
        topk: tuple[int, ...] = (1, 3, 5),
        thresholds_deg: tuple[float, ...] = (15.0, 30.0),
        monitor_split: str = DEFAULT_MONITOR_SPLIT,
        init_weights: str | None = None,
    ) -> None:
        super().__init__(topk=topk, thresholds_deg=thresholds_deg, monitor_split=monitor_split)
        unet = unet if unet is not None else UNetConfig()
        if isinstance(unet, dict):
            unet = UNetConfig(**unet)
        if loss not in ("l2", "l1"):
            raise ValueError(f"loss must be 'l2' or 'l1', got {loss!r}")
        unknown = set(test_settings) - set(TEST_SETTINGS)
        if unknown or not test_settings:
            raise ValueError(f"test_settings: unknown or empty {sorted(unknown) or test_settings}")
        # plain types only (LightningCLI re-reads them with weights_only=True), and the class
        # path so `test --ckpt_path` knows which module the checkpoint holds
        hparams = {name: value for name, value in locals().items() if name in _INIT_ARGS}
        self.save_hyperparameters({
            **hparams, "unet": asdict(unet), "_class_path": f"{__name__}.{type(self).__qualname__}",
        })
        self.encoder = FrozenEncoder(encoder, subfolder=encoder_subfolder)
        self.unet = PoseConditionedUNet(unet)
        self.loss_name = loss
        self.lr, self.weight_decay = lr, weight_decay
        self.warmup_steps, self.cosine, self.min_lr_ratio = warmup_steps, cosine, min_lr_ratio
        self.val_template_level, self.test_template_level = val_template_level, test_template_level
        self.test_settings = list(test_settings)
        needs_head = [s for s in self.test_settings if s in _ESTIMATED]
        if needs_head and elevation_head is None:
            raise ValueError(f"test_settings: {needs_head[0]} needs elevation_head "
                             "(a shipped head's name, e.g. 'protocol', or a file)")
        self.elevation_head_source = elevation_head
        if not elevation_std_scale > 0:
            raise ValueError(f"elevation_std_scale {elevation_std_scale}: must be positive")
        self.elevation_std_scale = float(elevation_std_scale)
        if query_elevation_prior and elevation_head is None:
            raise ValueError("query_elevation_prior needs elevation_head (a shipped head's name, "
                             "e.g. 'protocol', or a file)")
        if not query_elevation_std_scale > 0:
            raise ValueError(f"query_elevation_std_scale {query_elevation_std_scale}: must be positive")
        self.query_elevation_prior = bool(query_elevation_prior)
        self.query_elevation_std_scale = float(query_elevation_std_scale)
        self.__dict__["_elevation_head"] = None  # loaded on first use; not part of the weights
        self.temperature, self.chunk_size = temperature, chunk_size
        self.two_way = check_two_way(two_way)
        self.mirror_pair = bool(mirror_pair)
        self.bank_dtype_choice = check_bank_dtype(bank_dtype)
        self._bank_dtype_on: tuple[torch.device, str] | None = None  # auto, resolved per device
        self.use_latent_cache = use_latent_cache
        self.init_weights = init_weights

    def on_fit_start(self) -> None:
        super().on_fit_start()
        if self.init_weights is not None and self.trainer.global_step == 0:
            self.load_unet_weights(self.init_weights)

    def load_unet_weights(self, source: str) -> None:
        """Copy the U-Net weights of a checkpoint / shipped model into this module's U-Net."""
        from nope_pl.errors import CheckpointError
        from nope_pl.inference.checkpoint import read_checkpoint

        ckpt = read_checkpoint(source, "model.init_args.init_weights")
        state = {k.removeprefix("unet."): v for k, v in ckpt.state_dict.items() if k.startswith("unet.")}
        try:
            self.unet.load_state_dict(state, strict=True)
        except RuntimeError as e:
            first = str(e).strip().splitlines()[0]
            raise CheckpointError(f"model.init_args.init_weights {source}: its U-Net does not fit "
                                  f"this model's unet config ({first})") from e
        log.info("U-Net initialised from %s (step %s)", source, ckpt.global_step)

    # ------------------------------------------------------------------ data wiring
    def setup(self, stage: str) -> None:
        super().setup(stage)
        dm = self.trainer.datamodule if self._trainer is not None else None
        if self.use_latent_cache and dm is not None and hasattr(dm, "attach_latents"):
            device = self.trainer.strategy.root_device
            self.encoder.to(device)
            dm.attach_latents(self.encoder, device=device, mirrored=self.reads_mirror(stage))

    def reads_mirror(self, stage: str) -> bool:
        """Whether this stage reads the views flipped left-right (then they are encoded too):
        to estimate elevations (of the references, or of the queries for
        ``query_elevation_prior``) with a head read with the mirror average, or for the
        mirrored pair's readings of the two-way candidates (``mirror_pair``)."""
        if stage not in ("test", "predict"):
            return False
        reads = _QUERY_PRIOR if self.query_elevation_prior else _ESTIMATED
        estimates = any(s in reads for s in self.test_settings)
        return (estimates and self.elevation_head.config.mirror_average) or bool(self.two_way and self.mirror_pair)

    def latents(self, batch: PairBatch) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, c, h, w) reference and query latents: cached ones, else encoded now."""
        ref = batch.ref_latent if batch.ref_latent is not None else self.encoder.encode(batch.ref_image)
        query = (
            batch.query_latent
            if batch.query_latent is not None
            else self.encoder.encode(batch.query_image)
        )
        return ref, query

    # ------------------------------------------------------------------ training
    def latent_loss(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        if self.loss_name == "l2":
            return F.mse_loss(pred, target)
        return F.l1_loss(pred, target)

    def training_step(self, batch: PairBatch, batch_idx: int) -> torch.Tensor:
        ref, query = self.latents(batch)
        loss = self.latent_loss(self.unet(ref, batch.R_query_ref), query)
        self.log("train/loss", loss, prog_bar=True, batch_size=len(batch))
        return loss

    def validation_step(self, batch: PairBatch, batch_idx: int, dataloader_idx: int = 0) -> None:
        ref, query = self.latents(batch)
        loss = self.latent_loss(self.unet(ref, batch.R_query_ref), query)
        split = self._split_name(dataloader_idx)
        self.log(f"val/{split}/loss", loss, batch_size=len(batch), add_dataloader_idx=False,
                 sync_dist=True)
        super().validation_step(batch, batch_idx, dataloader_idx)

    def configure_optimizers(self):
        optimizer = torch.optim.AdamW(self.unet.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        schedule = warmup_cosine_scheduler(
            optimizer, max(0, self.warmup_steps), max(1, total_training_steps(self) or 1),
            cosine=self.cosine, min_ratio=self.min_lr_ratio,
        )
        return {"optimizer": optimizer, "lr_scheduler": schedule}

    # ------------------------------------------------------------------ evaluation
    def eval_settings(self, stage: str) -> list[str]:
        return ["benchmark"] if stage == "val" else list(self.test_settings)

    def _template_level(self) -> int:
        trainer = self._trainer
        coarse = trainer is not None and (trainer.validating or trainer.sanity_checking)
        return self.val_template_level if coarse else self.test_template_level

    def templates(
        self, batch: PairBatch, setting: str, level: int, ref_latent: torch.Tensor | None = None
    ) -> TemplateSet:
        """Candidate ``R_query_ref`` (B, N, 3, 3) for every pair under a template ``setting``
        (``reference_frame_hint`` takes each reference's true elevation as the hint,
        ``reference_frame_estimated`` the elevation head's estimate from ``ref_latent``)."""
        if setting == "reference_frame_estimated":
            polar = self.estimate_elevation(ref_latent, self.flipped_latent(batch)).polar_deg
            polar = (polar * 10).round() / 10  # 0.1 degree: identical references share templates
            return templates_for("reference_frame_hint", level, polar_deg=polar.tolist(),
                                 batch_size=len(batch), dtype=batch.R_ref.dtype)
        return templates_for(setting, level, R_ref=batch.R_ref)

    @property
    def elevation_head(self):
        """The elevation estimator, loaded (and checked against the encoder) on first use."""
        if self.__dict__.get("_elevation_head") is None and self.elevation_head_source is not None:
            from nope_pl.models.elevation import load_head

            head, _ = load_head(self.elevation_head_source, self.encoder.fingerprint)
            self.__dict__["_elevation_head"] = head
        return self.__dict__.get("_elevation_head")

    def estimate_elevation(self, latent: torch.Tensor, mirror_latent: torch.Tensor | None = None):
        """(B, c, h, w) latents (and, for a head read with the mirror average, the latents of
        the images flipped left-right) -> :class:`~nope_pl.models.elevation.ElevationEstimate`."""
        head = self.elevation_head
        if head is None:
            raise ValueError("no elevation_head: give one to estimate the reference elevation")
        mirror = None if mirror_latent is None else mirror_latent.float()
        return head.to(latent.device).estimate(latent.float(), mirror)

    def flipped_latent(self, batch: PairBatch, side: str = "ref") -> torch.Tensor | None:
        """The latents of the batch's references (``side="query"``: queries) flipped left-right
        when the elevation head is read with the mirror average, else None."""
        if not self.elevation_head.config.mirror_average:
            return None
        return self.mirrored_latent(batch, side)

    def mirrored_latent(self, batch: PairBatch, side: str = "ref") -> torch.Tensor:
        """(B, c, h, w) the latents of the batch's references (``side="query"``: queries)
        flipped left-right: the cached ones where the batch's own latents are the cached ones
        too, else encoded from the served images (a sweep that degrades a query drops its
        latent, so the flipped one is encoded from the degraded image as well)."""
        cached, image = getattr(batch, f"{side}_latent_mirror"), getattr(batch, f"{side}_image")
        if cached is not None and getattr(batch, f"{side}_latent") is not None:
            return cached
        if image is None:
            raise ValueError(f"the {side} latents flipped left-right are needed (a head read with the "
                             f"mirror average, or mirror_pair): the batch needs the {side} images or "
                             "their flipped latents (attach_latents(mirrored=True))")
        return self.encoder.encode(image.flip(-1))

    def query_log_prior(self, batch: PairBatch, query_latent: torch.Tensor, directions: torch.Tensor,
                        setting: str) -> torch.Tensor | None:
        """(B, N) log prior of the templates from the queries' estimated elevations
        (``query_elevation_prior``), or None where it does not apply. ``directions`` (N, 3) or
        (B, N, 3): the template grid in the object frame or the one the reference elevation set
        up (+z up)."""
        if not self.query_elevation_prior or setting not in _QUERY_PRIOR or self._validating():
            return None
        estimate = self.estimate_elevation(query_latent, self.flipped_latent(batch, "query"))
        return estimate.template_log_prior(directions, self.query_elevation_std_scale)

    def evaluation_options(self) -> dict:
        """The options that decided this module's test figures (:attr:`EVALUATION_HPARAMS`, as
        in use now; ``bank_dtype`` resolved), written beside them by
        :class:`~nope_pl.lit.callbacks.ResultsWriter` so that every table says how it was made."""
        held_as = {"elevation_head": "elevation_head_source", "bank_dtype": "bank_dtype_choice"}
        options = {name: getattr(self, held_as.get(name, name)) for name in self.EVALUATION_HPARAMS}
        options["bank_dtype"] = self.resolved_bank_dtype()
        return {name: list(v) if isinstance(v, tuple) else v for name, v in options.items()}

    def resolved_bank_dtype(self) -> str:
        """The bank precision in use: ``bank_dtype``, with ``auto`` resolved for the device the
        module is on (once per device, said in the log; a module moved to another device
        resolves again)."""
        if self.bank_dtype_choice != "auto":
            return self.bank_dtype_choice
        if self._bank_dtype_on is None or self._bank_dtype_on[0] != self.device:
            self._bank_dtype_on = (self.device, preferred_bank_dtype(self.device))
            log.info("bank_dtype auto: %s on %s", self._bank_dtype_on[1], self.device)
        return self._bank_dtype_on[1]

    def reference_banks(
        self, batch: PairBatch, ref_latent: torch.Tensor, setting: str
    ) -> ReferenceBanks | tuple[list[ReferenceBanks], torch.Tensor]:
        """Template banks of the batch's distinct references, memoised for the last batch;
        for ``reference_frame_marginal`` one per elevation hypothesis, with their log weights.

        A sweep evaluates the same references against many variants of the queries (e.g.
        occlusion ratios): the banks, the expensive part, are then predicted once. The memo is
        keyed by the identity of the reference latent tensor (held, so never recycled).
        """
        level = self._template_level()
        key = (setting, level)
        memo = getattr(self, "_bank_memo", None)
        if memo is not None and memo[0] is ref_latent and memo[1] == key:
            return memo[2]
        # pairs of one batch come from one split: (object, reference view) identifies a reference
        ref_key = batch.object_idx * 100 + batch.view_idx[:, 0]

        def banks_of(templates: TemplateSet) -> ReferenceBanks:
            return build_reference_banks(
                self.unet, ref_latent, templates, ref_key, self.chunk_size,
                bank_torch_dtype(self.resolved_bank_dtype()),
            )

        if setting == "reference_frame_marginal":
            elevations, log_weight = self.estimate_elevation(
                ref_latent, self.flipped_latent(batch)).hypotheses(
                self.elevation_std_scale)
            polar = ((90.0 - elevations) * 10).round() / 10  # (B, 3), 0.1 degree as above
            result = ([banks_of(templates_for("reference_frame_hint", level, polar_deg=polar[:, h].tolist(),
                                              batch_size=len(batch), dtype=batch.R_ref.dtype))
                       for h in range(polar.shape[1])], log_weight)
        else:
            result = banks_of(self.templates(batch, setting, level, ref_latent))
        self._bank_memo = (ref_latent, key, result)
        return result

    def _validating(self) -> bool:
        """Whether this is ``fit``'s or ``validate``'s validation: there the benchmark setting
        is ranked as the curves of every run were (forward, no query evidence)."""
        trainer = self._trainer
        return trainer is not None and (trainer.validating or trainer.sanity_checking)

    def ranking_two_way(self) -> int:
        """The candidates re-scored backwards now: :attr:`two_way` in ``test`` and ``predict``,
        0 in validation (``fit``'s curves and ``validate`` rank forward)."""
        return 0 if self._validating() else self.two_way

    def predict_topk(self, batch: PairBatch, k: int, setting: str) -> PosePrediction:
        ref, query = self.latents(batch)
        banks = self.reference_banks(batch, ref, setting)
        temperature = "auto" if self.temperature is None else self.temperature
        first = banks[0][0] if setting == "reference_frame_marginal" else banks
        grid = first.bank.directions  # (N, 3) shared, or (U, N, 3): each pair's through inverse
        grid = grid[first.inverse] if grid.dim() == 3 else grid
        prior = self.query_log_prior(batch, query, grid, setting)
        two_way = self.ranking_two_way()
        n = max(k, two_way)  # the candidates the two-way scoring checks backwards
        if setting == "reference_frame_marginal":
            result = match_pairs_marginal(*banks, query, n, temperature, log_prior=prior)
        else:
            result = match_pairs(banks, query, n, temperature, log_prior=prior)
        if two_way:
            mirror = ((self.mirrored_latent(batch, "ref"), self.mirrored_latent(batch, "query"))
                      if self.mirror_pair else None)
            result = rescore_two_way(self.unet, ref, query, result, grid, k, self.chunk_size,
                                     bank_torch_dtype(self.resolved_bank_dtype()), mirror=mirror)
        return PosePrediction(
            R_topk=result.topk_R,
            scores=result.log_prob.gather(1, result.topk_idx),
            extras={"entropy": result.ambiguity.entropy, "num_modes": result.ambiguity.num_modes},
        )


_INIT_ARGS = [name for name in inspect.signature(NopeModule.__init__).parameters if name not in ("self", "unet")]

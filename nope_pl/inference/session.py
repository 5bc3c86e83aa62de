"""A pose session: one model, its templates and the inputs shared by many (reference, query)
pairs — what ``python -m nope_pl pose`` runs, as a library.

    from nope_pl.inference.session import PairSpec, PoseOptions, PoseSession

    session = PoseSession(PoseOptions())          # the shipped default model, nothing known
    record = session.run(PairSpec(id="", ref="ref.jpg", query="q.jpg",
                                  ref_mask="ref_mask.png", query_mask="q_mask.png"), Path("out"))

:meth:`PoseSession.run` estimates one pair, writes ``pose.json`` (and ``pose.png`` /
``check.png``) and returns the ``pose.json`` record; :meth:`PoseSession.track` runs one
reference against a sequence of frames. The template bank of a reference is built once and
reused by every pair or frame that shares it.

Errors are :class:`~nope_pl.inference.images.InputError` naming the parameter they concern
(``ref_pose``, ``ckpt``, ...). ``names`` maps parameters to what the caller calls them: the CLI
passes its flags (``--ref-pose``), so the same check speaks the user's language in both places.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path

from nope_pl.geometry import Symmetry
from nope_pl.inference.images import (
    DEFAULT_MARGIN,
    InputError,
    InputWarning,
    PreparedImage,
    load_image,
)
from nope_pl.inference.inputs import PairSpec, RecordViews, read_pose_file, read_record
from nope_pl.inference.nope import ESTIMATED_SETTINGS, QUERY_ELEVATION_CHOICES
from nope_pl.retrieval import resolve_template_setting
from nope_pl.retrieval.two_way import DEFAULT_MIRROR_PAIR, DEFAULT_TWO_WAY, check_two_way

__all__ = ["EMBEDDED_IMAGE_SIZE", "PairSpec", "PoseOptions", "PoseSession"]

#: Input size of the embedded encoder, used in CAD mode when nothing else says it.
EMBEDDED_IMAGE_SIZE = 64

#: template placements a session can be asked for (``auto``: the most informed the inputs allow)
TEMPLATE_CHOICES = ("auto", "benchmark", "reference_frame", "reference_frame_hint",
                    "reference_frame_estimated", "reference_frame_marginal")


@dataclass
class PoseOptions:
    """Everything a session needs to know before the first pair (docs/pose.md).

    Model: ``ckpt`` (a checkpoint file or a shipped model's name; None: the shipped default),
    ``image_size`` (None: the checkpoint's), ``encoder`` (None: the checkpoint's; CAD mode also
    ``pixels``), ``device``. Templates: ``templates`` (one of :data:`TEMPLATE_CHOICES`),
    ``elevation_head`` (``auto`` | a shipped head's name | a file | ``none``), ``bank_dtype``
    (``auto`` | float32 | bfloat16 | float16), ``template_level`` (icosphere level 0-4), ``topk``,
    ``temperature`` (a float, ``auto``, or None: the model's). Inputs: ``margin`` (crop margin
    per side; None: whole images), ``exposure_match`` (each query brought to its reference's
    brightness before matching), ``query_elevation`` (``auto`` | ``off``: the query's
    estimated elevation weighs the templates when the reference elevation is estimated or given),
    ``two_way`` (the forward top-``two_way`` templates re-scored by the reference predicted back
    from the query; 0 off; default :data:`~nope_pl.retrieval.two_way.DEFAULT_TWO_WAY`),
    ``mirror_pair`` (those candidates also read on both images flipped left-right; default
    :data:`~nope_pl.retrieval.two_way.DEFAULT_MIRROR_PAIR`). CAD templates: ``cad`` / ``cad_mesh`` (the mesh to render),
    ``hemisphere``; ``mesh`` for ``check.png``; ``up_axis`` of mesh files; ``record``
    (``SPLIT_DIR:IDX``, a dataset object: mesh, symmetry, view poses). ``figures``: write
    ``pose.png`` / ``check.png`` beside ``pose.json``.
    """

    ckpt: str | None = None
    image_size: int | None = None
    device: str = "cpu"
    encoder: str | None = None
    templates: str = "auto"
    elevation_head: str = "auto"
    bank_dtype: str = "auto"
    template_level: int = 2
    topk: int = 5
    temperature: float | str | None = None
    margin: float | None = DEFAULT_MARGIN
    exposure_match: bool = False
    query_elevation: str = "auto"
    two_way: int = DEFAULT_TWO_WAY
    mirror_pair: bool = DEFAULT_MIRROR_PAIR
    cad: bool = False
    cad_mesh: str | None = None
    mesh: str | None = None
    up_axis: str = "z"
    hemisphere: str = "upper"
    record: str | None = None
    figures: bool = True

    def check(self, names: Mapping[str, str] | None = None) -> PoseOptions:
        """Raise :class:`InputError` naming the first option out of range; return self."""
        n = _namer(names)
        if not 0 <= self.template_level <= 4:
            raise InputError(f"{n('template_level')} {self.template_level}: icosphere levels are 0-4")
        if self.topk < 1:
            raise InputError(f"{n('topk')} {self.topk}: must be at least 1")
        if self.margin is not None and self.margin < 0:
            raise InputError(f"{n('margin')} {self.margin}: must be >= 0")
        if self.image_size is not None and self.image_size < 1:
            raise InputError(f"{n('image_size')} {self.image_size}: must be positive")
        if self.query_elevation not in QUERY_ELEVATION_CHOICES:
            raise InputError(f"{n('query_elevation')} {self.query_elevation!r}: one of "
                             f"{', '.join(QUERY_ELEVATION_CHOICES)}")
        try:
            check_two_way(self.two_way, n("two_way"))
        except ValueError as e:
            raise InputError(str(e)) from None
        if self.templates not in TEMPLATE_CHOICES:
            raise InputError(f"{n('templates')} {self.templates!r}: one of {', '.join(TEMPLATE_CHOICES)}")
        return self

    def parsed_temperature(self, names: Mapping[str, str] | None = None) -> float | str | None:
        t = self.temperature
        if t is None or t == "auto" or isinstance(t, (int, float)):
            return t
        try:
            return float(t)
        except ValueError:
            raise InputError(f"{_namer(names)('temperature')} {t!r}: a number or 'auto'") from None


def _namer(names: Mapping[str, str] | None):
    names = names or {}
    return lambda param: names.get(param, param)


class PoseSession:
    """One model and what the pairs of one invocation share: templates, record, mesh, banks.

    Args:
        options: :class:`PoseOptions`.
        names: parameter -> the name messages use for it (the CLI passes its flags).
    """

    def __init__(self, options: PoseOptions | None = None, names: Mapping[str, str] | None = None) -> None:
        self.options = options = (options or PoseOptions()).check(names)
        self.names = dict(names or {})
        n = self._n
        self.cad = bool(options.cad_mesh or options.cad)
        self.record: RecordViews | None = read_record(options.record, n("record")) if options.record else None
        self.mesh = None
        if options.cad_mesh or options.mesh:
            from nope_pl.inference.cad import load_mesh

            param = "cad_mesh" if options.cad_mesh else "mesh"
            self.mesh = load_mesh(options.cad_mesh or options.mesh, name=n(param), up_axis=options.up_axis)
        elif self.record is not None and (self.cad or self.record.record.raw.get("mesh_source")):
            self.mesh = self.record.load_mesh()
        self.symmetry = self.record.record.symmetry if self.record is not None else Symmetry()
        temperature = options.parsed_temperature(self.names)
        self.checkpoint = options.ckpt  # what pose.json records (the resolved default included)
        if self.cad:
            self.estimator = self._cad_estimator(temperature or "auto")
        else:
            if not self.checkpoint:
                from nope_pl.inference.shipped import DEFAULT_MODEL, shipped_names

                if DEFAULT_MODEL not in shipped_names():
                    raise InputError(f"{n('ckpt')} is required: this installation has no default model "
                                     f"{DEFAULT_MODEL!r} (or {n('cad_mesh')} MESH for CAD templates)")
                self.checkpoint = DEFAULT_MODEL
            from nope_pl.inference.nope import NopePoseEstimator

            self.estimator = NopePoseEstimator.from_checkpoint(
                self.checkpoint,
                options.image_size,
                device=options.device,
                encoder=options.encoder,
                names=self._checkpoint_names(),
                elevation_head=options.elevation_head,
                bank_dtype=options.bank_dtype,
                level=options.template_level,
                k=options.topk,
                temperature=temperature,
                margin=options.margin,
                exposure_match=options.exposure_match,
                query_elevation=options.query_elevation,
                two_way=options.two_way,
                mirror_pair=options.mirror_pair,
            )
        self.image_size = self.estimator.image_size
        self._banks: dict[tuple, object] = {}

    def _n(self, param: str) -> str:
        return self.names.get(param, param)

    def _checkpoint_names(self) -> dict[str, str]:
        return {"ckpt_path": self._n("ckpt"), "image_size": self._n("image_size"), "encoder": self._n("encoder")}

    def _cad_estimator(self, temperature):
        from nope_pl.inference.cad import CadPoseEstimator

        o, n = self.options, self._n
        if self.mesh is None:
            raise InputError(f"{n('cad')} needs the object's mesh: {n('cad_mesh')} MESH, {n('mesh')} "
                             f"or {n('record')}")
        if o.encoder == "pixels":
            from nope_pl.inference.cad import PixelEncoder

            encoder, image_size = PixelEncoder(), o.image_size or EMBEDDED_IMAGE_SIZE
        elif o.ckpt:  # the checkpoint's encoder (or --encoder) and input size
            from nope_pl.inference.nope import NopePoseEstimator

            nope = NopePoseEstimator.from_checkpoint(o.ckpt, o.image_size, device=o.device, encoder=o.encoder,
                                                     names=self._checkpoint_names())
            encoder, image_size = nope.model.encoder, nope.image_size
        else:
            from nope_pl.models.encoder import FrozenEncoder

            try:
                encoder = FrozenEncoder(o.encoder or "embedded").to(o.device)
            except FileNotFoundError as e:
                raise InputError(f"{n('encoder')}: {e}") from e
            image_size = o.image_size or EMBEDDED_IMAGE_SIZE
        return CadPoseEstimator(
            encoder,
            self.mesh,
            image_size,
            level=o.template_level,
            hemisphere=o.hemisphere,
            k=o.topk,
            temperature=temperature,
            margin=o.margin,
            device=o.device,
        )

    # -------------------------------------------------------------- inputs of a pair
    def load(self, path: str, mask: str | None, bbox: str | None, param: str) -> PreparedImage:
        """One image as the model's input; ``param`` (``ref`` / ``query``) names it in messages."""
        return load_image(path, self.image_size, mask, bbox, self.options.margin, self._n(param))

    def known_rotation(self, path_image: str | None, pose_file: str | None, param: str):
        """Known rotation of an image: its pose file, else its record view, else None."""
        if pose_file:
            return read_pose_file(pose_file, self._n(param))
        if path_image and self.record is not None:
            return self.record.rotation_of(path_image)
        return None

    def load_reference(self, pair: PairSpec) -> PreparedImage:
        """The reference of ``pair``, its warnings printed (prefixed with the pair's place)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InputWarning)
            try:
                ref = self.load(pair.ref, pair.ref_mask, pair.ref_bbox, "ref")
            except InputError as e:
                raise InputError(f"{pair.where}{e}") from e
        for message in ref.warnings:
            print(f"warning: {pair.where}{message}", file=sys.stderr)
        return ref

    # -------------------------------------------------------------- one pair
    def run(self, pair: PairSpec, out_dir: Path) -> dict:
        """Estimate one pair, write its files into ``out_dir``, return its pose.json record."""
        w, n = pair.where, self._n
        try:
            with warnings.catch_warnings():  # printed below, once every input is known good
                warnings.simplefilter("ignore", InputWarning)
                query = self.load(pair.query, pair.query_mask, pair.query_bbox, "query")
                ref = None
                if pair.ref:
                    ref = self.load(pair.ref, pair.ref_mask, pair.ref_bbox, "ref")
            R_ref = self.known_rotation(pair.ref, pair.ref_pose, "ref_pose")
            R_query_true = self.known_rotation(pair.query, pair.query_pose, "query_pose")
        except InputError as e:
            raise InputError(f"{w}{e}") from e
        for image in (ref, query):
            for message in image.warnings if image is not None else ():
                print(f"warning: {w}{message}", file=sys.stderr)
        if self.cad:
            result = self.estimator.estimate(query, R_ref=R_ref, reference=ref)
        else:
            if ref is None:
                raise InputError(f"{w}{n('ref')} is required (NOPE needs a reference image)")
            bank = self.reference_bank(ref, pair, R_ref)
            result = self.estimator.match(bank, query)
        if R_query_true is not None and (result.frame == "absolute" or R_ref is not None):
            result.compare(R_query_true, R_ref, self.symmetry)
        result.extras = {
            **result.extras,
            "image_size": self.image_size,
            "crop_margin": self.options.margin,  # null: whole images (--no-crop)
            "inputs": {
                name: None
                if img is None
                else {
                    "path": img.source,
                    "bbox": list(img.bbox),
                    "crop_box": list(img.crop_box),
                    "source_size": list(img.source_size),
                    "warnings": list(img.warnings),
                }
                for name, img in (("ref", ref), ("query", query))
            },
            **({"checkpoint": str(self.checkpoint)} if self.checkpoint else {}),
            **({"bank_dtype": self.estimator.bank_dtype} if hasattr(self.estimator, "bank_dtype") else {}),
            **({"record": self.record.spec} if self.record is not None else {}),
        }
        from nope_pl.atomic import atomic_write_json

        out_dir.mkdir(parents=True, exist_ok=True)
        record = result.to_dict()
        atomic_write_json(out_dir / "pose.json", record)  # strict JSON: no NaN can slip in
        if self.options.figures:
            self._figures(result, ref, query, R_ref, R_query_true, out_dir, pair)
        return record

    def reference_bank(self, ref: PreparedImage, pair: PairSpec, R_ref):
        """The template bank of a reference, predicted once per distinct reference."""
        n = self._n
        polar = None if pair.ref_elevation_deg is None else 90.0 - pair.ref_elevation_deg
        templates = self.options.templates
        estimated = templates if templates in ESTIMATED_SETTINGS else None  # forced: the image decides
        if estimated:
            given = [n(flag) for flag, value in (("ref_pose", R_ref), ("ref_elevation_deg", polar))
                     if value is not None]
            if given:
                raise InputError(f"{pair.where}{n('templates')} {templates} estimates the reference "
                                 f"elevation from the image, but {' and '.join(given)} gives it: "
                                 f"use {n('templates')} auto")
            if self.estimator.elevation_head is None:
                raise InputError(f"{pair.where}{n('templates')} {templates} needs an elevation head "
                                 f"({n('elevation_head')} is none, or none is made for this model's encoder)")
            setting = templates
        else:
            try:
                setting = resolve_template_setting(templates, R_ref is not None, polar is not None)
            except ValueError as e:  # the library names parameters; say which inputs give them
                given = str(e).replace("(R_ref)", f"({n('ref_pose')} or a {n('record')} view)").replace(
                    "(polar_deg)", f"({n('ref_elevation_deg')})")
                raise InputError(f"{pair.where}{n('templates')} {templates}: {given}") from e
        estimate = templates == "auto" or estimated is not None  # nothing known: estimate the elevation
        if setting == "reference_frame":
            polar = None
        if setting == "reference_frame_hint" and polar is None:
            from nope_pl.geometry import camera_polar_deg

            polar = float(camera_polar_deg(R_ref))
        R_bank = R_ref if setting == "benchmark" else None
        key = (
            ref.source,
            pair.ref_mask,
            pair.ref_bbox,
            setting,
            polar,
            None if R_bank is None else tuple(R_bank.flatten().tolist()),
        )
        if key not in self._banks:
            self._banks[key] = self.estimator.reference_bank(ref, R_bank, polar, estimate, estimated)
        return self._banks[key]

    # -------------------------------------------------------------- many frames
    def track(self, pair: PairSpec, frames: Iterable, query_bbox: str | None = None):
        """One reference (``pair.ref``), every frame of ``frames`` (from
        :func:`nope_pl.inference.sequence.iter_frames`): the bank once, one record per frame.

        Returns the :class:`~nope_pl.inference.sequence.SequenceResult` (``bank_s`` set) and
        the bank (its ``template_setting`` and ``ref_elevation``).
        """
        import time

        from nope_pl.inference.sequence import track

        n = self._n
        if self.cad or not pair.ref:
            raise InputError(f"{n('query_dir')}/{n('query_video')} need NOPE (not {n('cad')}) and one "
                             f"{n('ref')}")
        ref = self.load_reference(pair)
        R_ref = self.known_rotation(pair.ref, pair.ref_pose, "ref_pose")
        start = time.perf_counter()
        bank = self.reference_bank(ref, pair, R_ref)
        bank_s = time.perf_counter() - start
        result = track(self.estimator, bank, frames, bbox=query_bbox)
        result.bank_s = bank_s
        return result, bank

    # -------------------------------------------------------------- figures
    def _figures(self, result, ref, query, R_ref, R_query_true, out_dir: Path, pair) -> None:
        from nope_pl.inference.figures import save_result_figure
        from nope_pl.inference.visual_check import save_visual_check

        R_query_pred = result.R_query
        if R_query_pred is None and R_ref is not None and result.frame == "relative":
            R_query_pred = result.R_query_ref @ R_ref  # reference_frame templates, pose known
        best = None
        if result.frame == "absolute" and ref is None:
            best = self.estimator.templates.images[result.pred_idx]
        title = f"{Path(pair.query).name}: {result.mode}, {result.template_setting} templates"
        save_result_figure(
            out_dir / "pose.png",
            result,
            query.image,
            None if ref is None else ref.image,
            best,
            title=title,
        )
        if self.mesh is not None and R_query_pred is not None:
            save_visual_check(
                out_dir / "check.png",
                query,
                self.mesh,
                R_query_pred,
                R_query_true,
                title=title,
                margin=self.options.margin,
            )
        elif self.mesh is not None:
            n = self._n
            print(
                f"{pair.where}note: no check.png: the predicted absolute pose needs the "
                f"reference pose ({n('ref_pose')} or a {n('record')} view)",
                file=sys.stderr,
            )


def option_names() -> tuple[str, ...]:
    """The fields of :class:`PoseOptions` (the CLI builds one from its flags by these)."""
    return tuple(f.name for f in fields(PoseOptions))

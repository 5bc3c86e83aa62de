"""The outcome of estimating one query's pose: candidates, distribution, ambiguity, frames.

Two kinds of template banks give two kinds of candidate rotations (``PoseResult.frame``):

- ``"relative"`` (NOPE: templates predicted from the reference): each candidate is an
  ``R_query_ref`` (reference camera -> query camera, docs/conventions.md). The query's absolute rotation
  follows only when the reference pose is known: ``R_query = R_query_ref @ R_ref``.
- ``"absolute"`` (CAD templates: true renders of the object): each candidate is an
  ``R_query`` (object -> query camera). The relative rotation follows when a reference pose is
  known or estimated: ``R_query_ref = R_query @ R_ref.T``.

Template ``directions`` (centre -> template camera) are in the object frame: the true one for
benchmark and CAD templates, an assumed one (reference at azimuth 0, upright) for templates
placed from the reference camera alone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import torch
from torch import Tensor

from nope_pl.geometry import Symmetry, relative_rotation
from nope_pl.metrics.functional import pose_error_deg_from_symmetry
from nope_pl.retrieval import DISTINCT_POOL, MatchResult, distinct_candidates, distinct_confidence

__all__ = ["GroundTruth", "PoseResult", "RefPoseSource", "camera_direction"]

#: How the reference pose in a result is known: given (dataset record / file), assumed (templates
#: placed from the reference camera alone), estimated (CAD matching of the reference), or absent.
RefPoseSource = Literal["known", "assumed", "estimated", "none"]

CONVENTION = (
    "OpenCV cameras (+x right, +y down, +z forward); rotations act on column vectors; "
    "R_query (R_ref) maps object to query (reference) camera coordinates; "
    "R_query_ref = R_query @ R_ref.T maps reference-camera to query-camera coordinates."
)


def camera_direction(R_cam_obj: Tensor) -> Tensor:
    """(..., 3) direction object centre -> camera of look-at cameras (minus the third row)."""
    return -R_cam_obj[..., 2, :]


@dataclass
class GroundTruth:
    """Errors of a result against a known pose, symmetry-aware (degrees)."""

    R_query_ref: Tensor | None  # (3, 3) true relative rotation, when the reference pose is known
    R_query: Tensor | None  # (3, 3) true absolute rotation, when known
    error_deg: float  # top-1 error
    topk_error_deg: list[float]  # error of each top-k candidate, in rank order
    distinct_error_deg: list[float]  # error of each distinct hypothesis, in rank order
    template_idx: int  # the template closest to the truth (the best any method could do)
    template_error_deg: float  # its error: the template grid's share of the error


@dataclass
class PoseResult:
    """Pose estimate of one query; see the module docstring for the two frames."""

    mode: Literal["nope", "cad"]
    template_setting: str  # benchmark | reference_frame | reference_frame_hint | reference_frame_estimated | reference_frame_marginal | cad
    template_level: int
    frame: Literal["relative", "absolute"]
    candidates: Tensor  # (N, 3, 3) rotation of each template, in ``frame``
    directions: Tensor  # (N, 3) template camera directions, object frame
    distances: Tensor  # (N,) mean squared latent distance to each template
    prob: Tensor  # (N,) distribution over the templates
    temperature: float
    topk_idx: Tensor  # (K,) long, best first
    entropy: float  # nats
    normalized_entropy: float  # entropy / log N
    mode_indices: list[int]  # distinct modes, strongest first
    mode_mass: list[float]
    is_ambiguous: bool
    R_ref: Tensor | None = None  # (3, 3) object -> reference camera (see ``ref_pose_source``)
    ref_pose_source: RefPoseSource = "none"
    ground_truth: GroundTruth | None = None
    #: the reference elevation behind the templates: {"source": known | given | estimated |
    #: none, "elevation_deg", "std_deg" and "head" when estimated}
    ref_elevation: dict | None = None
    #: the query's own elevation when it weighed the templates (``query_elevation``):
    #: {"elevation_deg", "std_deg", "head", "read"}; None when it was not used
    query_elevation: dict | None = None
    #: how many forward candidates were re-scored backwards (:mod:`nope_pl.retrieval.two_way`;
    #: the distribution and top-k are the two-way ones); 0: forward only
    two_way: int = 0
    #: whether those candidates were also read on the pair flipped left-right
    #: (:func:`~nope_pl.retrieval.two_way.mirrored_distances`)
    mirror_pair: bool = False
    #: (max(K, 2),) long: distinct hypotheses, best first: the most probable templates, each at
    #: least 30 degrees from every better one kept, among the
    #: :data:`~nope_pl.retrieval.DISTINCT_POOL` most probable
    #: (:func:`~nope_pl.retrieval.distinct_candidates`); the first is the top-1, the second the
    #: best alternative :attr:`confidence` weighs it against. Where fewer are that far apart,
    #: the next most probable fill the list
    distinct_idx: Tensor | None = None
    extras: dict = field(default_factory=dict)  # e.g. input file names and crop boxes

    @classmethod
    def from_match(
        cls,
        match: MatchResult,
        i: int,
        *,
        mode: Literal["nope", "cad"],
        template_setting: str,
        template_level: int,
        frame: Literal["relative", "absolute"],
        candidates: Tensor,
        directions: Tensor,
        R_ref: Tensor | None = None,
        ref_pose_source: RefPoseSource = "none",
    ) -> PoseResult:
        """Item ``i`` of a batched :class:`~nope_pl.retrieval.MatchResult`."""
        amb = match.ambiguity
        modes = amb.mode_indices[i]
        keep = modes >= 0
        topk_idx = match.topk_idx[i].detach().cpu()
        order = match.prob[i].detach().cpu().argsort(descending=True, stable=True)
        ranked = torch.cat([topk_idx, order[~torch.isin(order, topk_idx)]])[: max(len(topk_idx), DISTINCT_POOL)]
        R_ranked = candidates.detach().float().cpu()[ranked]
        return cls(
            mode=mode,
            template_setting=template_setting,
            template_level=template_level,
            frame=frame,
            candidates=candidates.detach().float().cpu(),
            directions=directions.detach().float().cpu(),
            distances=match.distances[i].detach().float().cpu(),
            prob=match.prob[i].detach().float().cpu(),
            temperature=float(match.temperature[i]),
            topk_idx=topk_idx,
            entropy=float(amb.entropy[i]),
            normalized_entropy=float(amb.normalized_entropy[i]),
            mode_indices=[int(m) for m in modes[keep]],
            mode_mass=[float(m) for m in amb.mode_mass[i][keep]],
            is_ambiguous=bool(amb.is_ambiguous[i]),
            R_ref=None if R_ref is None else R_ref.detach().float().cpu(),
            ref_pose_source=ref_pose_source,
            distinct_idx=ranked[distinct_candidates(R_ranked[None], min(max(len(topk_idx), 2), len(ranked)))[0]],
        )

    # ---------------------------------------------------------------- derived rotations
    @property
    def num_templates(self) -> int:
        return self.candidates.shape[0]

    @property
    def distinct_hypotheses(self) -> Tensor:
        """(K,) the first K of :attr:`distinct_idx` (K: the top-k's), or the top-k where a
        result was built without them."""
        return self.topk_idx if self.distinct_idx is None else self.distinct_idx[: len(self.topk_idx)]

    @property
    def confidence(self) -> float | None:
        """How far to trust the top-1, higher is better: the gap in latent distance (the
        ranking's score, two-way and mirrored where they ran) between the top-1 and the best
        answer at least 30 degrees away (:func:`~nope_pl.retrieval.distinct_confidence`). Not
        a probability. None without an alternative (fewer than two templates)."""
        if self.distinct_idx is None or len(self.distinct_idx) < 2:
            return None
        log_p = torch.log(self.prob.clamp_min(torch.finfo(self.prob.dtype).tiny))
        return float(distinct_confidence(log_p[None], self.distinct_idx[None], self.temperature)[0])

    @property
    def pred_idx(self) -> int:
        return int(self.topk_idx[0])

    @property
    def R_ref_usable(self) -> bool:
        """Whether ``R_ref`` relates the candidates to the other frame (not just assumed)."""
        return self.R_ref is not None and self.ref_pose_source in ("known", "estimated")

    def relative(self, idx: Tensor | int) -> Tensor | None:
        """``R_query_ref`` (..., 3, 3) of template(s) ``idx``, or None when it is not defined."""
        R = self.candidates[idx]
        if self.frame == "relative":
            return R
        return relative_rotation(R, self.R_ref) if self.R_ref_usable else None

    def absolute(self, idx: Tensor | int) -> Tensor | None:
        """``R_query`` (..., 3, 3) of template(s) ``idx``, or None when it is not defined."""
        R = self.candidates[idx]
        if self.frame == "absolute":
            return R
        return R @ self.R_ref if self.R_ref_usable else None

    @property
    def R_query_ref(self) -> Tensor | None:
        """(3, 3) top-1 relative rotation reference camera -> query camera."""
        return self.relative(self.pred_idx)

    @property
    def R_query(self) -> Tensor | None:
        """(3, 3) top-1 absolute rotation object -> query camera."""
        return self.absolute(self.pred_idx)

    @property
    def ref_direction(self) -> Tensor | None:
        """(3,) reference camera direction in the object frame (known, assumed or estimated)."""
        return None if self.R_ref is None else camera_direction(self.R_ref)

    # ---------------------------------------------------------------- evaluation
    def compare(
        self,
        R_query: Tensor,
        R_ref: Tensor | None = None,
        symmetry: Symmetry | None = None,
    ) -> GroundTruth:
        """Errors against the true query pose (and the true reference pose for NOPE results).

        Relative candidates are compared with ``R_query @ R_ref.T`` (``R_ref`` required),
        absolute ones with ``R_query``. Symmetric objects count every equivalent pose as right
        (:func:`nope_pl.metrics.functional.pose_error_deg`). Stores and returns the result.
        """
        symmetry = symmetry or Symmetry()
        R_query = R_query.detach().float().cpu()
        if self.frame == "relative":
            if R_ref is None:
                raise ValueError("comparing relative candidates needs the true reference pose")
            R_ref_true = R_ref.detach().float().cpu()
            gt = relative_rotation(R_query, R_ref_true)
        else:
            R_ref_true = torch.eye(3)  # an absolute pose is the relative one to an identity camera
            gt = R_query
        errors = pose_error_deg_from_symmetry(
            self.candidates.unsqueeze(0), gt.unsqueeze(0), R_ref_true.unsqueeze(0), symmetry
        )[0]  # (N,)
        best = int(errors.argmin())
        self.ground_truth = GroundTruth(
            R_query_ref=relative_rotation(R_query, R_ref_true) if R_ref is not None else None,
            R_query=R_query,
            error_deg=float(errors[self.pred_idx]),
            topk_error_deg=[float(errors[j]) for j in self.topk_idx],
            distinct_error_deg=[float(errors[j]) for j in self.distinct_hypotheses],
            template_idx=best,
            template_error_deg=float(errors[best]),
        )
        return self.ground_truth

    # ---------------------------------------------------------------- serialisation
    def to_dict(self) -> dict:
        """The ``pose.json`` record (see docs/pose.md for the schema)."""

        def mat(R: Tensor | None):
            return None if R is None else [[float(x) for x in row] for row in R.tolist()]

        def ranked(indices: Tensor) -> list[dict]:
            return [
                {
                    "rank": rank + 1,
                    "template_index": j,
                    "score": float(self.prob[j]),
                    "distance": float(self.distances[j]),
                    "R_query_ref": mat(self.relative(j)),
                    "R_query": mat(self.absolute(j)),
                    "direction": [float(x) for x in self.directions[j]],
                }
                for rank, j in enumerate(indices.tolist())
            ]

        out = {
            "schema_version": 1,
            "convention": CONVENTION,
            "mode": self.mode,
            "template_setting": self.template_setting,
            "template_level": self.template_level,
            "num_templates": self.num_templates,
            "R_query_ref": mat(self.R_query_ref),
            "R_query": mat(self.R_query),
            "R_ref": mat(self.R_ref),
            "ref_pose_source": self.ref_pose_source,
            "ref_elevation": self.ref_elevation,
            "query_elevation": self.query_elevation,
            "two_way": self.two_way,
            "mirror_pair": self.mirror_pair,
            "score": float(self.prob[self.pred_idx]),
            "confidence": self.confidence,
            "temperature": self.temperature,
            "topk": ranked(self.topk_idx),
            "distinct": ranked(self.distinct_hypotheses),
            "ambiguity": {
                "entropy": self.entropy,
                "normalized_entropy": self.normalized_entropy,
                "num_modes": len(self.mode_indices),
                "is_ambiguous": self.is_ambiguous,
                "modes": [
                    {
                        "template_index": j,
                        "mass": m,
                        "R_query_ref": mat(self.relative(j)),
                        "R_query": mat(self.absolute(j)),
                        "direction": [float(x) for x in self.directions[j]],
                    }
                    for j, m in zip(self.mode_indices, self.mode_mass, strict=True)
                ],
            },
        }
        if self.ground_truth is not None:
            g = self.ground_truth
            out["ground_truth"] = {
                "R_query_ref": mat(g.R_query_ref),
                "R_query": mat(g.R_query),
                "error_deg": g.error_deg,
                "topk_error_deg": g.topk_error_deg,
                "distinct_error_deg": g.distinct_error_deg,
                "template_index": g.template_idx,
                "template_error_deg": g.template_error_deg,
            }
        out.update(self.extras)
        return out

"""Retrieval: template banks of predicted latents, and matching a query against them."""

from nope_pl.retrieval.ambiguity import (
    AmbiguityConfig,
    AmbiguitySummary,
    ViewpointGraph,
    find_modes,
    summarize_ambiguity,
    viewpoint_graph,
)
from nope_pl.retrieval.bank import (
    DEFAULT_CHUNK_SIZE,
    TEMPLATE_SETTINGS,
    TemplateBank,
    TemplateSet,
    TemplateSetting,
    UNetCallable,
    benchmark_templates,
    build_template_bank,
    directions_from_rotations,
    reference_frame_templates,
    resolve_template_setting,
    templates_for,
)
from nope_pl.retrieval.matching import (
    AUTO_TEMPERATURE_FRACTION,
    MatchResult,
    log_probabilities,
    match,
    resolve_temperature,
    squared_l2_distances,
)

__all__ = [
    "AUTO_TEMPERATURE_FRACTION",
    "AmbiguityConfig",
    "AmbiguitySummary",
    "DEFAULT_CHUNK_SIZE",
    "MatchResult",
    "TEMPLATE_SETTINGS",
    "TemplateSetting",
    "TemplateBank",
    "TemplateSet",
    "UNetCallable",
    "ViewpointGraph",
    "benchmark_templates",
    "build_template_bank",
    "directions_from_rotations",
    "find_modes",
    "log_probabilities",
    "match",
    "reference_frame_templates",
    "resolve_template_setting",
    "resolve_temperature",
    "squared_l2_distances",
    "summarize_ambiguity",
    "templates_for",
    "viewpoint_graph",
]

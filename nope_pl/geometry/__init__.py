"""Geometry conventions: the single home of frames, relative rotations, 6D and template grids."""

from nope_pl.geometry.conventions import (
    OBJECT_UP,
    camera_polar_deg,
    camera_position_from_spherical,
    invert_T,
    look_at,
    make_T,
    opencv_to_opengl,
    relative_rotation,
    sample_upper_hemisphere_poses,
    spherical_from_direction,
)
from nope_pl.geometry.rotations import (
    POSE_ATOL,
    is_rotation,
    matrix_to_rotation_6d,
    pose_problem,
    rotation_6d_to_matrix,
    rotation_about_axis,
)
from nope_pl.geometry.symmetry import Symmetry, SymmetryKind
from nope_pl.geometry.viewpoints import (
    assumed_reference_rotation,
    benchmark_template_rotations,
    icosphere_directions,
    nearest_neighbour_spacing_deg,
    reference_frame_template_rotations,
    template_poses,
    template_rotations,
    viewpoint_directions,
)

__all__ = [
    "OBJECT_UP",
    "POSE_ATOL",
    "Symmetry",
    "SymmetryKind",
    "assumed_reference_rotation",
    "benchmark_template_rotations",
    "camera_polar_deg",
    "camera_position_from_spherical",
    "icosphere_directions",
    "invert_T",
    "is_rotation",
    "look_at",
    "make_T",
    "matrix_to_rotation_6d",
    "pose_problem",
    "nearest_neighbour_spacing_deg",
    "opencv_to_opengl",
    "reference_frame_template_rotations",
    "relative_rotation",
    "rotation_6d_to_matrix",
    "rotation_about_axis",
    "sample_upper_hemisphere_poses",
    "spherical_from_direction",
    "template_poses",
    "template_rotations",
    "viewpoint_directions",
]

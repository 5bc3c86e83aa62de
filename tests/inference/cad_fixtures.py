"""Constants and helpers of the CAD-template tests (importable, unlike conftest)."""

from __future__ import annotations

#: The CAD tests' object: a procedural car (not rotationally symmetric, textured).
CAD_OBJECT = ("car", 3)
#: Source render size of the benchmark views: larger than the model input, so `pose` crops and
#: resizes as it would for a photo.
VIEW_SIZE = 128


def cad_encoder_name() -> str:
    """The shipped encoder when its asset is installed, else downsampled pixels.

    Pixels are enough for these tests: templates and queries are renders of the same mesh, so
    the nearest template in pixel space is the right one up to the grid spacing. The shipped
    encoder is what a user would run; prefer it whenever it is there.
    """
    from nope_pl.models.encoder import embedded_encoder_dir

    return "embedded" if (embedded_encoder_dir() / "config.json").is_file() else "pixels"

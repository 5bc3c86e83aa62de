"""Pins the Symmetry record: expressed in the object's own frame, serialisable, validated."""

from __future__ import annotations

import pytest

from nope_pl.data.batch import SYMMETRY_KIND_CODES
from nope_pl.geometry import Symmetry


def test_default_is_no_symmetry_about_object_up():
    assert Symmetry() == Symmetry(kind="none", axis=(0.0, 0.0, 1.0), order=1)


@pytest.mark.parametrize(
    "symmetry",
    [Symmetry(), Symmetry("continuous"), Symmetry("discrete", axis=(1.0, 0.0, 0.0), order=4)],
)
def test_dict_round_trip(symmetry):
    """What the dataset metadata stores (``to_dict``) reads back unchanged."""
    assert Symmetry.from_dict(symmetry.to_dict()) == symmetry


def test_missing_metadata_means_no_symmetry():
    assert Symmetry.from_dict(None) == Symmetry()
    assert Symmetry.from_dict({}) == Symmetry()


@pytest.mark.parametrize(
    "kwargs",
    [{"kind": "spherical"}, {"kind": "discrete", "order": 1}, {"axis": (0.0, 1.0)}],
)
def test_invalid_symmetries_raise(kwargs):
    with pytest.raises(ValueError):
        Symmetry(**kwargs)


def test_every_kind_has_a_batch_code():
    """Batched tensors carry kinds as the integer codes of SYMMETRY_KIND_CODES."""
    assert set(SYMMETRY_KIND_CODES) == {"none", "continuous", "discrete"}
    assert len(set(SYMMETRY_KIND_CODES.values())) == 3

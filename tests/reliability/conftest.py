"""Shared inputs of the reliability tests (tiny checkpoint and dataset: tests/conftest.py)."""

from __future__ import annotations

import pytest


@pytest.fixture
def tiny_image(tiny_dataset) -> str:
    return str(tiny_dataset / "unseen" / "images" / "000000" / "000000_ref.png")

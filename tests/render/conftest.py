"""Shared fixtures of the render tests."""

import pytest


@pytest.fixture(scope="session")
def renderer64():
    from nope_pl.render import Renderer

    with Renderer(64) as r:
        yield r

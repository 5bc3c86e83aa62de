"""The entry point's malloc tuning: applied on glibc, skippable by environment variable."""

import sys

import pytest

from nope_pl.runtime import tune_cpu_allocator


def test_disabled_by_environment(monkeypatch):
    monkeypatch.setenv("NOPE_PL_MALLOC_TUNING", "0")
    assert tune_cpu_allocator() is False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_applied_on_linux(monkeypatch):
    monkeypatch.delenv("NOPE_PL_MALLOC_TUNING", raising=False)
    assert tune_cpu_allocator() is True
    assert tune_cpu_allocator() is True  # idempotent

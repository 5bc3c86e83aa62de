"""The entry point's malloc tuning (applied on glibc, skippable by environment variable) and
the one table of template-bank precisions."""

import sys

import pytest
import torch

from nope_pl.runtime import BANK_DTYPES, bank_torch_dtype, check_bank_dtype, tune_cpu_allocator


def test_disabled_by_environment(monkeypatch):
    monkeypatch.setenv("NOPE_PL_MALLOC_TUNING", "0")
    assert tune_cpu_allocator() is False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_applied_on_linux(monkeypatch):
    monkeypatch.delenv("NOPE_PL_MALLOC_TUNING", raising=False)
    assert tune_cpu_allocator() is True
    assert tune_cpu_allocator() is True  # idempotent


def test_bank_precisions_map_to_autocast_dtypes():
    """float32 means no autocast (the model's own precision); the halves are torch's dtypes."""
    assert BANK_DTYPES == ("float32", "bfloat16", "float16")
    assert [bank_torch_dtype(n) for n in BANK_DTYPES] == [None, torch.bfloat16, torch.float16]


def test_bad_bank_precision_names_the_option():
    assert check_bank_dtype("auto") == "auto"
    with pytest.raises(ValueError, match=r"--bank-dtype 'bf16': expected auto, float32, bfloat16, float16"):
        check_bank_dtype("bf16", "--bank-dtype")
    with pytest.raises(ValueError, match=r"bank_dtype 'auto': expected float32, bfloat16, float16"):
        bank_torch_dtype("auto")  # a precision must be resolved before a bank is built

"""Process-level runtime tuning applied once by the ``python -m nope_pl`` entry point.

glibc's malloc serves blocks above ``M_MMAP_THRESHOLD`` (128 KiB to 32 MiB, adaptive) with
fresh ``mmap`` calls and hands them back with ``munmap`` when freed. PyTorch's CPU allocator
has no cache, so a U-Net forward over a chunk of templates maps, touches and unmaps hundreds of
MiB per call: the kernel zero-fills every page again and the process spends as much time in
``sys`` as in ``user`` (measured: 1.62 -> 0.89 ms per template item at chunk 1024, sys time
12 s -> 0.2 s; ``python -m nope_pl benchmark allocator`` prints both side by side). Raising the mmap
threshold and disabling trimming keeps freed blocks in the heap for reuse, which is what
jemalloc/tcmalloc do by default. GPU runs are unaffected (CUDA has its own caching allocator).

Set ``NOPE_PL_MALLOC_TUNING=0`` to leave malloc alone.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

__all__ = [
    "BANK_DTYPES",
    "bank_torch_dtype",
    "check_bank_dtype",
    "native_bf16_cpu",
    "preferred_bank_dtype",
    "tune_cpu_allocator",
]

#: the template-bank precisions a user can name (``auto`` picks one: :func:`preferred_bank_dtype`)
BANK_DTYPES = ("float32", "bfloat16", "float16")

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_BYTES = 1 << 30  # blocks below 1 GiB come from the heap and are reused
_TRIM_THRESHOLD_BYTES = (1 << 31) - 1  # never return freed heap memory to the OS eagerly


def tune_cpu_allocator() -> bool:
    """Make glibc malloc keep large freed blocks for reuse. Returns True when applied.

    A no-op (False) outside Linux/glibc or when ``NOPE_PL_MALLOC_TUNING=0``.
    """
    if os.environ.get("NOPE_PL_MALLOC_TUNING", "1") == "0" or not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c") or "libc.so.6"
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl or another libc without mallopt
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES) == 1
    ok = mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES) == 1 and ok
    return ok


def native_bf16_cpu() -> bool:
    """True when this CPU computes bfloat16 natively (AVX512_BF16 or AMX), from /proc/cpuinfo.

    Measured (docs/results.md, "Runtime"): with native support the 337-template bank of the CPU
    U-Net is about 2x faster in bfloat16; without it (AVX-512 alone) bfloat16 is about 2x
    SLOWER (1.98 s against 0.93 s in float32).
    """
    try:
        with open("/proc/cpuinfo") as f:
            flags = f.read()
    except OSError:
        return False
    return "avx512_bf16" in flags or "amx_bf16" in flags


def preferred_bank_dtype(device) -> str:
    """The template-bank precision to use by default on ``device``: ``bfloat16`` on a CPU with
    native bfloat16 and on a GPU that supports it, ``float16`` on older GPUs, else ``float32``."""
    import torch

    device = torch.device(device)
    if device.type == "cuda":
        return "bfloat16" if torch.cuda.is_bf16_supported() else "float16"
    if device.type == "cpu" and native_bf16_cpu():
        return "bfloat16"
    return "float32"


def check_bank_dtype(name: str, option: str = "bank_dtype", allow_auto: bool = True) -> str:
    """``name`` if it is one of :data:`BANK_DTYPES` (or ``auto`` where allowed), else a
    ValueError naming ``option`` and the choices."""
    if name in BANK_DTYPES or (allow_auto and name == "auto"):
        return name
    choices = ("auto", *BANK_DTYPES) if allow_auto else BANK_DTYPES
    raise ValueError(f"{option} {name!r}: expected {', '.join(choices)}")


def bank_torch_dtype(name: str):
    """The dtype a bank of precision ``name`` is predicted in: ``None`` for ``float32`` (the
    model's own precision, no autocast), else ``torch.bfloat16`` / ``torch.float16``."""
    import torch

    check_bank_dtype(name, allow_auto=False)
    return None if name == "float32" else getattr(torch, name)  # BANK_DTYPES are torch names

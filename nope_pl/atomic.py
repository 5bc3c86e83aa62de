"""Atomic file writes: a kill at any moment leaves either the old file or the new one.

Every file a long job writes (latent caches, results tables, predictions, exported models,
rendered metadata; checkpoints through :class:`nope_pl.lit.resume.AtomicCheckpointIO`) goes
through here: the content is written to a temporary
sibling in the same folder, flushed, then renamed over the target with ``os.replace``, which
POSIX makes atomic. A killed process leaves at worst a ``.tmp-<pid>`` file behind, never a
truncated target.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = [
    "atomic_directory",
    "atomic_path",
    "atomic_savefig",
    "atomic_write_json",
    "atomic_write_bytes",
    "atomic_write_text",
]


def _tmp_sibling(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path`` atomically.

    For writers that take a file name (``torch.save``, ``savefig``, ``np.savez``). The
    temporary keeps the target's suffix, so writers that look at it behave the same.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        with open(tmp, "rb+") as f:  # the data is on disk before the name points at it
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


@contextlib.contextmanager
def atomic_directory(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder to fill; on success it takes the place of ``path``.

    An existing ``path`` is moved aside, the new folder renamed in, then the old one deleted:
    two renames, so a kill leaves the old folder (possibly under ``.<name>.old-<pid>``, which
    the next call cleans up) or the complete new one, never a half-written folder.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    old = path.with_name(f".{path.name}.old-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        yield tmp
        if path.exists():
            os.replace(path, old)
        os.replace(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def atomic_write_json(path: str | Path, data: Any, indent: int | None = 2, **kwargs: Any) -> None:
    """Strict JSON (``NaN`` / ``Infinity`` refused: they are not JSON), written atomically."""
    import json

    atomic_write_text(path, json.dumps(data, indent=indent, allow_nan=False, **kwargs) + "\n")


def atomic_savefig(fig, path: str | Path, **savefig_kwargs: Any) -> Path:
    """``fig.savefig(path, ...)`` atomically (the format comes from the suffix, as usual)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **savefig_kwargs)
    return path

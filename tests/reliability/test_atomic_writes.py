"""Every file a long job writes is written atomically: a kill leaves the old file or the new.

Three layers: the helper survives a real SIGKILL mid-write; every writer of the package writes
only to temporaries (a source scan, so a new writer cannot slip in unguarded); and a writer
killed just before its rename keeps the old file (pose.json, the latent cache, exports).
"""

from __future__ import annotations

import ast
import json
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

import nope_pl
from nope_pl import atomic
from nope_pl.atomic import atomic_directory, atomic_path, atomic_write_json, atomic_write_text

PACKAGE = Path(nope_pl.__file__).parent
#: calls that write a file; their target must be a temporary (an atomic_path/_directory one)
WRITERS = {"write_text", "write_bytes", "savefig", "save_pretrained", "imwrite", "savez", "save"}


def test_sigkill_during_a_write_leaves_the_old_file(tmp_path):
    target = tmp_path / "results.json"
    target.write_text("old")
    script = textwrap.dedent(f"""
        import sys, time
        from nope_pl.atomic import atomic_path
        with atomic_path({str(target)!r}) as tmp:
            with open(tmp, "wb") as f:
                f.write(b"x" * 1_000_000)
                f.flush()
                print("writing", flush=True)
                time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert target.read_text() == "old"
    atomic_write_text(target, "new")
    assert target.read_text() == "new"


def _is_temporary(node: ast.AST) -> bool:
    return "tmp" in ast.unparse(node)


def _unguarded_writes() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "atomic.py":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
                continue
            name = node.func.attr
            if name not in WRITERS:
                continue
            if name in ("write_text", "write_bytes", "save_pretrained"):
                target = node.func.value  # path.write_text(...), model.save_pretrained(dir)
                if name == "save_pretrained":
                    target = node.args[0] if node.args else node.func.value
            elif name == "save" and ast.unparse(node.func.value) not in ("torch", "np"):
                continue  # e.g. Image.save on an object: not one of ours
            else:
                target = node.args[1] if name == "save" and len(node.args) > 1 else (
                    node.args[0] if node.args else node.func)
            if not _is_temporary(target):
                found.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: {ast.unparse(node)[:80]}")
    return found


def test_every_writer_writes_through_a_temporary():
    assert _unguarded_writes() == []


class _Killed(BaseException):
    pass


@pytest.fixture
def kill_before_rename(monkeypatch):
    """The process 'dies' between writing the temporary and renaming it over the target."""
    def replace(src, dst):
        raise _Killed

    monkeypatch.setattr(atomic.os, "replace", replace)


def test_helpers_keep_the_old_file_and_no_temporary(tmp_path, kill_before_rename):
    target = tmp_path / "a.json"
    target.write_text('{"old": 1}')
    with pytest.raises(_Killed):
        atomic_write_json(target, {"new": 2})
    assert json.loads(target.read_text()) == {"old": 1}
    with pytest.raises(_Killed), atomic_path(tmp_path / "b.pt") as tmp:
        torch.save(torch.zeros(3), tmp)
    assert not (tmp_path / "b.pt").exists()
    folder = tmp_path / "export"
    folder.mkdir()
    (folder / "config.json").write_text("old")
    with pytest.raises(_Killed), atomic_directory(folder) as tmp:
        (tmp / "config.json").write_text("new")
    assert (folder / "config.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "export"]


def test_json_is_strict(tmp_path):
    with pytest.raises(ValueError):
        atomic_write_json(tmp_path / "x.json", {"x": float("nan")})
    assert not (tmp_path / "x.json").exists()


def test_pose_json_survives_a_kill_during_the_rewrite(tiny_ckpt, tiny_image, tmp_path, monkeypatch):
    from nope_pl.cli import main

    out = tmp_path / "out"
    argv = ["pose", "--ckpt", str(tiny_ckpt), "--ref", tiny_image, "--query", tiny_image,
            "--out", str(out), "--no-figure", "--level", "0"]
    assert main(argv) == 0
    before = (out / "pose.json").read_text()
    monkeypatch.setattr(atomic.os, "replace", lambda src, dst: (_ for _ in ()).throw(_Killed()))
    with pytest.raises(_Killed):
        main([*argv[:-2], "--level", "1"])
    assert (out / "pose.json").read_text() == before  # the complete old record


def test_latent_cache_never_leaves_a_partial_file(tiny_dataset, tmp_path, monkeypatch):
    from fake_data import FakeEncoder

    from nope_pl.data.dataset import read_split
    from nope_pl.data.latent_cache import LatentCache

    cache = LatentCache(tmp_path / "cache")
    split = read_split(tiny_dataset, "unseen")
    monkeypatch.setattr(atomic.os, "replace", lambda src, dst: (_ for _ in ()).throw(_Killed()))
    with pytest.raises(_Killed):
        cache.get_or_compute(split, FakeEncoder(), 16)
    assert list((tmp_path / "cache").iterdir()) == []
    monkeypatch.undo()
    latents = cache.get_or_compute(split, FakeEncoder(), 16)
    assert cache.misses == 2 and latents.shape[:2] == (len(split), 10)
    assert json.loads(cache.path_for(split, FakeEncoder(), 16).with_suffix(".json").read_text())[
        "shape"] == list(latents.shape)

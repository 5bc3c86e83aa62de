"""A checkpoint file never runs code: every reader refuses a pickle that would call a function.

The crafted file is what an attacker would send: a dict whose pickle calls ``os.system`` when
it is read (``__reduce__``). Every entry point that takes a checkpoint (``pose --ckpt``,
``sweep occlusion --ckpt``, ``test --ckpt_path``, the Python API) must refuse it with one line
and leave no trace of the command.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch
from fake_data import write_tiny_autoencoder

from nope_pl.cli import main
from nope_pl.errors import CheckpointError
from nope_pl.inference import NopePoseEstimator, read_checkpoint

CONFIG = Path(__file__).parents[2] / "configs" / "quickstart.yaml"


class _RunsCode:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture
def evil_ckpt(tmp_path) -> tuple[Path, Path]:
    marker = tmp_path / "marker"
    path = tmp_path / "evil.ckpt"
    torch.save({"state_dict": {}, "hyper_parameters": {"x": _RunsCode(marker)}}, path)
    return path, marker


def test_the_crafted_file_does_run_code_when_loaded_unsafely(evil_ckpt):
    """The fixture is a real attack: torch.load(weights_only=False) executes it."""
    path, marker = evil_ckpt
    torch.load(path, weights_only=False)
    assert marker.exists()


def test_reader_refuses_it(evil_ckpt):
    path, marker = evil_ckpt
    with pytest.raises(CheckpointError, match="refused, reading it would run code"):
        read_checkpoint(path)
    with pytest.raises(CheckpointError, match="refused"):
        NopePoseEstimator.from_checkpoint(path)
    assert not marker.exists()


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err, err
    return err


def test_pose_refuses_it(evil_ckpt, tiny_image, tmp_path, capsys):
    path, marker = evil_ckpt
    rc = main(["pose", "--ckpt", str(path), "--ref", tiny_image, "--query", tiny_image,
               "--out", str(tmp_path / "out")])
    assert rc == 2 and not marker.exists()
    assert "refused" in _one_line_error(capsys)


def test_sweep_refuses_it(evil_ckpt, tmp_path, capsys):
    path, marker = evil_ckpt
    rc = main(["sweep", "occlusion", "--ckpt", str(path), "--out", str(tmp_path / "out")])
    assert rc == 2 and not marker.exists()
    assert "refused" in _one_line_error(capsys)


def test_lightning_test_refuses_it(evil_ckpt, fake_dataset, tmp_path, capsys):
    path, marker = evil_ckpt
    rc = main(["test", "--config", str(CONFIG), f"--ckpt_path={path}",
               f"--data.init_args.root={fake_dataset}", "--data.init_args.render=null",
               f"--model.init_args.encoder={write_tiny_autoencoder(tmp_path / 'ae')}",
               f"--trainer.default_root_dir={tmp_path / 'run'}", "--trainer.logger=false"])
    assert rc == 2 and not marker.exists()
    assert "refused" in _one_line_error(capsys)


def test_truncated_and_foreign_files_are_one_line_errors(tmp_path, capsys):
    text = tmp_path / "notes.ckpt"
    text.write_text("not a checkpoint")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        read_checkpoint(text)
    plain = tmp_path / "weights.ckpt"
    torch.save({"weight": torch.zeros(2)}, plain)
    with pytest.raises(CheckpointError, match="no 'state_dict' entry"):
        read_checkpoint(plain)
    foreign = tmp_path / "foreign.ckpt"
    torch.save({"state_dict": {}, "nope_pl_class": "os:system"}, foreign)
    with pytest.raises(CheckpointError, match="not a nope_pl model"):
        read_checkpoint(foreign).module_class()


def test_a_real_checkpoint_reads_weights_only(tiny_ckpt):
    ckpt = read_checkpoint(tiny_ckpt)
    assert ckpt.class_path == "nope_pl.lit.nope:NopeModule" and ckpt.image_size == 16
    model = ckpt.build()
    assert not model.training
    weights = model.state_dict()
    for name, value in ckpt.state_dict.items():  # every stored weight (the encoder: referenced)
        assert torch.equal(weights[name], value), name


def test_a_checkpoint_of_the_wrong_kind_is_one_line(tiny_ckpt, fake_dataset, tmp_path, capsys):
    """A NOPE checkpoint under the PIZZA config: named, not a traceback."""
    pizza = Path(__file__).parents[2] / "configs" / "baselines" / "pizza_quickstart.yaml"
    rc = main(["test", "--config", str(pizza), f"--ckpt_path={tiny_ckpt}",
               f"--data.init_args.root={fake_dataset}", "--data.init_args.render=null",
               f"--trainer.default_root_dir={tmp_path / 'run'}", "--trainer.logger=false"])
    assert rc == 2
    err = _one_line_error(capsys)
    assert "holds a NopeModule" in err and "PizzaModule" in err


def test_checkpoints_reference_the_frozen_encoder_instead_of_storing_it(tiny_ckpt, tmp_path):
    raw = torch.load(tiny_ckpt, weights_only=True)
    assert not [k for k in raw["state_dict"] if k.startswith("encoder.")]
    assert set(raw["nope_pl_encoder"]) == {"source", "fingerprint"}
    model = read_checkpoint(tiny_ckpt).build()  # the encoder's weights come from its source
    assert model.encoder.fingerprint == raw["nope_pl_encoder"]["fingerprint"]
    # another encoder than the one it was trained with: refused, naming both
    from fake_data import write_tiny_autoencoder

    other = write_tiny_autoencoder(tmp_path / "other_ae", seed=123)
    with pytest.raises(CheckpointError, match="fingerprint .* but the encoder given now"):
        read_checkpoint(tiny_ckpt).build(encoder=str(other))

"""A SLURM requeue, played for real on 2 CPU processes (gloo): SIGUSR1 mid-run makes Lightning
save its pre-emption checkpoint and call `scontrol requeue` (a stand-in on PATH records it);
the job ends; the re-queued job runs the same command, and `--ckpt_path last` continues from
the pre-emption checkpoint: the step counter goes on, in the same run directory."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from fake_data import write_tiny_autoencoder

ROOT = Path(__file__).parents[2]
STEPS, SIGNAL_AT = 24, 9


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _overlay(tmp: Path, marker: Path) -> Path:
    path = tmp / "overlay.yaml"
    path.write_text(f"""
trainer:
  accelerator: cpu
  devices: 2
  num_nodes: 1
  strategy: ddp
  max_steps: {STEPS}
  limit_val_batches: 0
  log_every_n_steps: 1
  enable_progress_bar: false
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args: {{save_dir: {tmp / 'logs'}, name: nope}}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args: {{every_n_train_steps: 4, save_top_k: 0, save_last: true}}
    - class_path: nope_pl.lit.callbacks.LogProgress
    - class_path: signal_at_step.SignalAtStep
      init_args: {{step: {SIGNAL_AT}, marker: {marker}}}
""")
    return path


def _job(tmp: Path, dataset: Path, ae: Path, marker: Path, port: int) -> list[subprocess.CompletedProcess]:
    """One SLURM job step: 2 tasks of the same command (what `srun` starts)."""
    cmd = [
        sys.executable, "-m", "nope_pl", "fit",
        "--config", str(ROOT / "configs" / "quickstart.yaml"), "--config", str(_overlay(tmp, marker)),
        f"--data.init_args.root={dataset}", "--data.init_args.render=null",
        "--data.init_args.image_size=32", "--data.init_args.batch_size=8",
        f"--model.init_args.encoder={ae}", "--model.init_args.unet.base_channels=8",
        "--model.init_args.unet.pose_embed_dim=16", "--model.init_args.warmup_steps=3",
        f"--trainer.default_root_dir={tmp / 'root'}", "--ckpt_path", "last",
    ]
    bin_dir = tmp / "bin"
    bin_dir.mkdir(exist_ok=True)
    scontrol = bin_dir / "scontrol"
    scontrol.write_text(f"#!/bin/sh\necho \"$@\" >> {tmp / 'requeued.txt'}\n")
    scontrol.chmod(0o755)
    procs = []
    for rank in (0, 1):
        env = {**os.environ,
               "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[1] / "reliability"), str(ROOT)]),
               "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}", "OMP_NUM_THREADS": "1",
               "SLURM_JOB_ID": "4242", "SLURM_JOB_NAME": "nope_pl", "SLURM_NTASKS": "2",
               "SLURM_NTASKS_PER_NODE": "2", "SLURM_NNODES": "1", "SLURM_NODEID": "0",
               "SLURM_PROCID": str(rank), "SLURM_LOCALID": str(rank), "SLURM_NODELIST": "localhost",
               "MASTER_ADDR": "127.0.0.1", "MASTER_PORT": str(port)}
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                      env=env, cwd=tmp))
    results = []
    deadline = time.monotonic() + 300
    for p in procs:
        try:
            out, err = p.communicate(timeout=max(1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            for q in procs:
                q.kill()
            raise
        results.append(subprocess.CompletedProcess(p.args, p.returncode, out, err))
    return results


@pytest.mark.slow
def test_sigusr1_requeue_then_the_same_command_continues(fake_dataset, tmp_path):
    ae = write_tiny_autoencoder(tmp_path / "ae")
    marker = tmp_path / "signalled"
    first = _job(tmp_path, fake_dataset, ae, marker, _free_port())
    assert [r.returncode for r in first] == [-9, -9], first[0].stderr[-3000:]
    hpc = tmp_path / "root" / "hpc_ckpt_1.ckpt"
    assert torch.load(hpc, weights_only=True)["global_step"] == SIGNAL_AT
    assert (tmp_path / "requeued.txt").read_text().split() == ["requeue", "4242"]  # rank 0 only

    second = _job(tmp_path, fake_dataset, ae, marker, _free_port())
    assert [r.returncode for r in second] == [0, 0], second[0].stderr[-3000:]
    assert f"--ckpt_path last: resuming {hpc}" in second[0].stdout
    assert f"resumed at {SIGNAL_AT}" in second[0].stdout, second[0].stdout[-2000:]
    last = tmp_path / "logs" / "nope" / "version_0" / "checkpoints" / "last.ckpt"
    assert torch.load(last, weights_only=True)["global_step"] == STEPS
    assert sorted(p.name for p in (tmp_path / "logs" / "nope").iterdir()) == ["version_0"]

"""A 2-task SLURM job as Lightning sees it: the environment variables that `srun` sets for
`scripts/slurm/train.sbatch` (1 node, --ntasks-per-node=2) give world size 2 and each task its
own rank, with auto-requeue on SIGUSR1. No process group is started."""

from __future__ import annotations

import pytest
from lightning.fabric.plugins.environments import SLURMEnvironment


def _slurm_env(monkeypatch, procid: int) -> None:
    for key, value in {
        "SLURM_JOB_ID": "4242", "SLURM_JOB_NAME": "nope_pl", "SLURM_NTASKS": "2",
        "SLURM_NTASKS_PER_NODE": "2", "SLURM_NNODES": "1", "SLURM_NODEID": "0",
        "SLURM_PROCID": str(procid), "SLURM_LOCALID": str(procid),
        "SLURM_NODELIST": "node001", "SLURM_CPUS_PER_TASK": "1",
    }.items():
        monkeypatch.setenv(key, value)


@pytest.mark.parametrize("procid", [0, 1])
def test_a_two_task_job_resolves_world_size_and_ranks(monkeypatch, procid):
    _slurm_env(monkeypatch, procid)
    assert SLURMEnvironment.detect()
    import lightning.pytorch as pl

    trainer = pl.Trainer(accelerator="cpu", devices=2, num_nodes=1, strategy="ddp",
                         logger=False, enable_checkpointing=False, enable_progress_bar=False)
    env = trainer.strategy.cluster_environment
    assert isinstance(env, SLURMEnvironment) and env.auto_requeue
    assert trainer.world_size == 2 and trainer.num_devices == 2
    assert trainer.global_rank == procid and trainer.local_rank == procid
    assert trainer.node_rank == 0 and env.main_address == "node001"


def test_the_sbatch_script_matches_the_cluster_contract():
    """One task per GPU, the pre-emption signal 90 s before the end, requeue, resume."""
    from pathlib import Path

    text = (Path(__file__).parents[2] / "scripts" / "slurm" / "train.sbatch").read_text()
    for needed in ("#SBATCH --ntasks-per-node=4", "#SBATCH --gres=gpu:4",
                   "#SBATCH --signal=SIGUSR1@90", "#SBATCH --requeue",
                   "srun \"$PY\" -m nope_pl fit --config \"$CONFIG\" --ckpt_path last"):
        assert needed in text, needed

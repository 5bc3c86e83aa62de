#!/usr/bin/env bash
# NOPE training on a SLURM cluster: one task per GPU, Lightning's SLURMEnvironment picks up the
# ranks, and a pre-empted or timed-out job re-queues itself and resumes from last.ckpt.
#
#   sbatch scripts/slurm/train.sbatch                                  # 1 node x 4 GPUs
#   sbatch --nodes 4 scripts/slurm/train.sbatch --trainer.num_nodes 4  # 4 nodes
#   CONFIG=configs/quickstart.yaml sbatch scripts/slurm/train.sbatch
#
# Keep --ntasks-per-node equal to --gres=gpu:N and to trainer.devices (the paper config uses
# all GPUs of a node), and --nodes equal to --trainer.num_nodes.
#SBATCH --job-name=nope_pl
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=4
#SBATCH --gres=gpu:4
#SBATCH --cpus-per-task=8
#SBATCH --time=24:00:00
#SBATCH --signal=SIGUSR1@90
#SBATCH --requeue
#SBATCH --output=runs/slurm/%x-%j.log
set -euo pipefail
cd "${SLURM_SUBMIT_DIR:-$(dirname "$0")/../..}"
mkdir -p runs/slurm
CONFIG="${CONFIG:-configs/paper.yaml}"
PY="${PY:-.venv/bin/python}"

# 1. The dataset, rendered once (a no-op when complete). For a large render, run shards as a
#    job array first: sbatch --array=0-15 --wrap "$PY -m nope_pl render --config \
#    configs/render/paper.yaml --shard \$SLURM_ARRAY_TASK_ID/16", then this job indexes it.
srun --ntasks=1 --nodes=1 "$PY" -m nope_pl render --config "configs/render/$(basename "$CONFIG")" --no-progress

# 2. Training. Lightning's SLURMEnvironment reads SLURM_NTASKS / SLURM_PROCID / SLURM_LOCALID;
#    on SIGUSR1 (90 s before the time limit or on pre-emption) it saves a checkpoint and
#    re-queues the job, which runs this same script again: --ckpt_path last then continues
#    from the run's last.ckpt in the same run directory (README, "Long jobs").
srun "$PY" -m nope_pl fit --config "$CONFIG" --ckpt_path last "$@"

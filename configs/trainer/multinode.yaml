# Device preset: DDP over several nodes. Set num_nodes to the job's node count (SLURM: the
# same as #SBATCH --nodes; scripts/slurm/train.sbatch passes it), devices to GPUs per node
# (-1: all). Lightning reads ranks from SLURM (or torchrun's environment). The U-Net uses
# GroupNorm, not BatchNorm, so sync_batchnorm would change nothing and stays off.
#   srun python -m nope_pl fit --config configs/paper.yaml --config configs/trainer/multinode.yaml --trainer.num_nodes 4
defaults: [ddp.yaml]
trainer:
  num_nodes: 2

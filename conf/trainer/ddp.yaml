# Distributed data parallel: one process per device, started by Lightning (it re-runs train.py).
# Here: 2 CPU processes talking over gloo. On GPUs (one node, or num_nodes > 1 under SLURM/torchrun):
#   python train.py trainer=ddp trainer.accelerator=gpu trainer.devices=4 \
#     trainer.strategy.process_group_backend=nccl trainer.precision=16-mixed
# data.batch_size is per process: the effective batch is batch_size * devices * num_nodes.
defaults:
  - default
  - _self_

strategy:
  _target_: lightning.pytorch.strategies.DDPStrategy
  process_group_backend: gloo
accelerator: cpu
devices: 2
num_nodes: 1
sync_batchnorm: false

# The default: a short run that finishes in a few minutes on a 2-core CPU (see docs/training.md).
# For a full run: trainer.max_epochs=100 trainer.limit_train_batches=null
defaults:
  - default
  - _self_

accelerator: cpu
devices: 1
max_epochs: 4
limit_train_batches: 100  # batches per epoch (of ~700 in the shipped PC-band mask training set)
deterministic: true

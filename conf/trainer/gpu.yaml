# One GPU with mixed precision. Pair with more loader workers, e.g. data.num_workers=8 data.pin_memory=true
defaults:
  - default
  - _self_

accelerator: gpu
devices: 1
precision: 16-mixed

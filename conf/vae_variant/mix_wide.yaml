# @package _global_
# mix with twice the channels (2.99 M parameters against 1.11 M; ~2.4x the step time).
defaults:
  - mix

model:
  width: 16
  max_channels: 128

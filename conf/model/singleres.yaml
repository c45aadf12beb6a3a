# The single-resolution ablation of the paper: the 64x64 branch only.
defaults:
  - multires
  - _self_

arch: singleres

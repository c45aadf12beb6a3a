# CageDataModule on PC-general (tools anywhere in the workspace); the shipped dataset by default.
defaults:
  - pc_band
  - _self_

root: ${paths.data_dir}/pc_general

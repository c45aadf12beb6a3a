# @package _global_
# mix, augmented by the 8 exact symmetries of the square instead of any-angle rotations.
defaults:
  - mix

data:
  augmentation: quarter

# @package _global_
# The floor: the dataset's training objects alone (240 on the cpu preset), no augmentation.
data:
  library_shapes: 0
  augmentation: none

# @package _global_
# 2,000 extra training shapes from the dataset's own mix (procedural, glyphs and mesh
# silhouettes, as its objects), none of them a val / test object in another pose.
data:
  library_shapes: 2000
  library_mix: dataset

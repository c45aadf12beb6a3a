# @package _global_
# The shipped VAE's recipe as it is (conf/model/vae.yaml, conf/data/objects.yaml): the dataset's
# training objects + 1,000 procedural library shapes (families and glyphs), any-angle rotations
# and mirrors, latent 128, width 8 / max_channels 64.

# ObjectImageDataModule: 256x256 images of a dataset's objects (its object table's split), plus
# library shapes for training; half of each batch inverted (the paper). Used by model=vae.
_target_: cagelearn.data.object_images.ObjectImageDataModule
root: ${paths.data_dir}/pc_band
library_shapes: 1000      # extra training objects: library shapes of library_seed (0: none)
library_seed: 1000        # not a dataset seed: these are not objects of any shipped/preset dataset
library_mix: procedural   # procedural (families + glyphs) | dataset (its mix: + mesh silhouettes)
cache_dir: ${paths.log_dir}/cache/vae_shapes   # the extra shapes' disks, made once (null: no cache)
image_size: 256           # the paper
augmentation: rotate      # rotate (any angle + mirror) | quarter (exact 90° turns + mirrors) | none
invert: true              # invert half of each batch (the paper)
batch_size: 32            # the paper
num_workers: 0
seed: ${seed}
pin_memory: false

# CageDataModule on PC-band (tools in the grasping band); the shipped dataset by default.
_target_: cagelearn.data.datamodule.CageDataModule
root: ${paths.data_dir}/pc_band
task: ${task.name}
n_objects: null           # null: every training object; N: a seeded subset of N training objects
cage_ratio: 0.1           # fraction of C_cage configurations in the mask training set (oversampled)
rotations: true           # augment with exact 90° rotations
eval_cage_fraction: 0.5   # C_cage fraction of the val/test sets (the paper: 50 %)
batch_size: 100           # as the paper
num_workers: 0
seed: ${seed}
pin_memory: false

# python -m data_gen [dataset=pc_band|pc_general] [preset=shipped|cpu|paper] [key=value ...]
defaults:
  - dataset: pc_band
  - _self_

preset: shipped          # picks n_objects / configs_per_object from dataset.sizes
n_objects: ${dataset.sizes.${preset}.n_objects}
configs_per_object: ${dataset.sizes.${preset}.configs_per_object}
seed: 0
out_dir: outputs/datasets/${dataset.name}-${preset}   # relative to where you launch

method: grid             # grid | rrt
labeller:                # options of cagelearn.caging.label for each method
  grid:
    cells_per_radius: 32   # translation step = object circumradius / this
    n_theta: null          # null: chosen so a rotation step moves the object <= one step
  rrt: {}

tool_diameter: 4.0       # ct_d, workspace units
tool_kinds: [disk, short_bar, long_bar]
n_tools: [3, 4]
max_disks: 100
mesh_fraction: 0.5       # objects that are silhouettes of pybullet_data's grasping meshes (the rest
                         # procedural + glyphs); needs the extra cagelearn[meshes]
mesh_slice: projection   # projection (top-down silhouette in a stable resting pose) | section
split: [0.8, 0.1, 0.1]   # train / val / test fractions of objects (disjoint)
configs_per_shard: 20000
boundary_children: 0     # > 0: per C_cage configuration of a training object, this many with one
boundary_shift: 1.5      #   tool moved (normal step, units per axis / radians), labelled and added
boundary_turn: 0.3       #   (near-boundary training data; val / test stay as sampled)

workers: 2
backend: local           # local | ray
ray_address: null        # null: start a local Ray; "auto" or "ray://HOST:PORT": join a cluster

hydra:
  run:
    dir: outputs/hydra/data_gen/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false

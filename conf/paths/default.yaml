# root_dir: the repository (train.py sets PROJECT_ROOT to its own directory); else the launch dir.
root_dir: ${oc.env:PROJECT_ROOT,${hydra:runtime.cwd}}
data_dir: ${paths.root_dir}/data            # the shipped datasets: data/pc_band, data/pc_general
log_dir: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}     # this run's directory: checkpoints, logs, metrics.json

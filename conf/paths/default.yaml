# root_dir: the repository (train.py and eval.py set PROJECT_ROOT to their directory); else the launch dir.
root_dir: ${oc.env:PROJECT_ROOT,.}
data_dir: ${paths.root_dir}/data            # the shipped datasets: data/pc_band, data/pc_general
log_dir: ${paths.root_dir}/outputs
output_dir: ${hydra:runtime.output_dir}     # this run's directory: checkpoints, logs, metrics.json

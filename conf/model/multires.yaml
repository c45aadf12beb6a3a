# CageMaskNN / CageClearanceNN with the paper's three resolution branches (64, 32, 16; Fig. 9).
_target_: cagelearn.models.lit.CageLitModule
task: ${task.name}
arch: multires
width: 8                  # channels at 32x32 (doubling per halving of the resolution)
dropout: 0.0
loss: mse                 # mask task: mse on the sigmoid output (the paper) | bce (with logits)
lr: 1.0e-3                # Adam, as the paper
weight_decay: 0.0
lr_schedule: constant     # constant (the paper) | cosine: per-step half cosine to 0 at trainer.max_steps
q_scale: 0.1              # clearance task: the network predicts q_cl * q_scale (the paper's scale)
channels_last: true       # channels-last memory format (faster convolutions on CPU)
compile: false
symmetry_views: 1         # evaluate as the mean over 1 | 2 | 4 | 8 symmetric copies of each image (the square's turns and mirrors)

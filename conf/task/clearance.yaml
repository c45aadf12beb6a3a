# CageClearanceNN: regress Q_cl on C_cage configurations (label scaled by model.q_scale).
name: clearance
monitor: val/mse
mode: min

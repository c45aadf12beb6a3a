# CageMaskNN: is the configuration in C_cage? (binary, positive class = in C_cage)
name: mask
monitor: val/auroc        # checkpointing and early stopping watch this metric ...
mode: max                 # ... and keep its maximum

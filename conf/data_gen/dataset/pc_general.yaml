# PC-general: tool reference points uniform over the workspace.
name: pc_general
mode: general
gamma: 6.0   # unused by this mode; kept so both datasets share one schema
sizes:
  shipped: {n_objects: 80, configs_per_object: 2000}  # committed in data/pc_general
  cpu: {n_objects: 300, configs_per_object: 5000}   # the paper's 5,000 per object
  paper: {n_objects: 3811, configs_per_object: 5000}  # 19.06 M configurations, as the paper

# PC-band: tool reference points in the grasping band (Def. 4), beta = a_e, gamma = 6.
name: pc_band
mode: band
gamma: 6.0
sizes:
  shipped: {n_objects: 80, configs_per_object: 1000}   # committed in data/pc_band
  cpu: {n_objects: 300, configs_per_object: 5000}
  paper: {n_objects: 772, configs_per_object: 4904}   # 3.79 M configurations, as the paper

# PC-band: tool reference points in the grasping band (Def. 4), beta = a_e, gamma = 6.
name: pc_band
mode: band
gamma: 6.0
sizes:
  shipped: {n_objects: 60, configs_per_object: 200}
  cpu: {n_objects: 300, configs_per_object: 400}
  paper: {n_objects: 772, configs_per_object: 4904}   # 3.79 M configurations, as the paper

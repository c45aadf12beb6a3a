# python eval.py task=noise [task.n_queries=500]  (docs/acquisition.md)
# Table 3 + Fig. 20: VAE and Hamming retrieval with salt-and-pepper noise / Gaussian blur on
# the query images; cages of the closest object judged on the undisturbed query.
_target_: cagelearn.evaluation.noise.NoiseTask
n_queries: null              # null: the dataset's test objects
metrics: [vae, hamming]
vae: pretrained              # the shipped VAE, a VAE checkpoint or a train.py run dir
salt_pepper: [0.005, 0.01, 0.05, 0.1]      # fraction of pixels set to 0 or 1
blur: [11, 21, 41, 61]                     # Gaussian kernel sizes; sigma as OpenCV computes it
n_rotations: 360
known_split: train
query_split: test
figure_family: hook

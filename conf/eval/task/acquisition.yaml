# python eval.py task=acquisition [task.n_queries=500] [query=PHOTO.png]  (docs/acquisition.md)
# Table 2 + Fig. 18 over novel objects, or (query=PATH) cages proposed for a photo (Fig. 21).
_target_: cagelearn.evaluation.acquisition.AcquisitionTask
n_queries: null              # null: the dataset's test objects; more: topped up with new shapes
metrics: [vae, hausdorff, hamming, random]
vae: ${paths.log_dir}/models/vae_pc_band   # VAE checkpoint or train.py run dir
# Network re-ranking (beyond the paper), one row per candidate order (needs models.*; []: none):
# retrieval = the retrieval's order, CageMaskNN filters; clearance = by CageClearanceNN's Q_cl
rerank: [retrieval, clearance]
rerank_metric: hamming       # candidates come from this retrieval's closest objects
rerank_objects: 5
rerank_cages: 1              # best partial cages per object among the candidates (val: 1 best)
threshold: 0.5               # CageMaskNN's C_cage threshold (chosen on the cpu preset's val split)
top_objects: 5
top_cages: 5
n_rotations: 360
known_split: train
query_split: test
figure_families: [washer, key, hook]
query: ${query}              # a photo or mask (PNG/JPG): write proposals.json and proposals.png
photo_metric: vae
n_proposals: 10
photo_cages: 20               # a photo's candidates: best cages per closest object

# python eval.py task=acquisition [task.n_queries=500] [query=PHOTO.png]  (docs/acquisition.md)
# Table 2 + Fig. 18 over novel objects, or (query=PATH) cages proposed for a photo (Fig. 21).
_target_: cagelearn.evaluation.acquisition.AcquisitionTask
n_queries: null              # null: the dataset's test objects; more: topped up with new shapes
metrics: [vae, hausdorff, hamming, random]
vae: pretrained              # the shipped VAE, a VAE checkpoint or a train.py run dir
# Network re-ranking (beyond the paper), one row per candidate order (needs models.*; []: none):
# retrieval = the retrieval's order, CageMaskNN filters; clearance = by CageClearanceNN's Q_cl
rerank: [retrieval, clearance]
rerank_metric: hamming       # candidates come from this retrieval's closest objects
rerank_objects: 5
rerank_cages: 1              # best partial cages per object among the candidates (val: 1 best)
threshold: null                # p_cage threshold; null: the calibrated mask network's (chosen on val)
top_objects: 5
top_cages: 5
n_rotations: 360
known_split: train
query_split: test
figure_families: [washer, key, hook]
query: ${query}              # photo/mask (PNG/JPG), mesh (.stl, .obj, .ply), polygon or disks (.npy, .json): proposals.json, .png
photo_metric: vae
n_proposals: 10
photo_cages: 20               # a photo's candidates: best cages per closest object
# The cage planner (docs/planning.md): query=PATH uses it by default; Table 2 gains its row.
proposer: planner            # planner (search, then verify) | retrieval (the paper's transfer)
keep_units: false            # mesh / polygon / disk queries: true = already in workspace units
planner: true                # Table 2's planner row (its top 25 from 25 proposals)
budget:                      # cagelearn.planning.PlanBudget: counts, so a seed fixes the result
  n_samples: 2000            # PC-band configurations sampled around the query
  n_formations: 500          # formations with every tool at the query's ends / concavities
  transfer_objects: 5        # closest known objects (rerank_metric) whose cages seed the search
  transfer_cages: 10         # best cages taken from each
  n_verify: 24               # best-screened candidates verified at full resolution
  n_verify_formed: 8         # ... and best-screened formations, apart
  n_verify_enclosed: 8       # ... and enclosures (4 tools boxing the query in, gaps 1-3 units),
                             # the largest coarse margin first; 0: none made
  refine_rounds: 3           # most refinement rounds (each: perturb, screen, verify)
  refine_parents: 4
  refine_children: 16
  refine_verify: 8
  extra_sample_rounds: 2     # while no cage is verified: sample n_samples more, screen, verify
  rescue_rounds: 3           # while still none: refine the near misses (largest margin first)
  finer_grids: [1.5, 2.0]    # while still none: verify the near misses on finer grids, each factor
                             # times the grid before (1.5x, then 3x; a smaller error bound); the
                             # first with a cage is used on
  gate_rounds: 4             # narrow the gates of the most robust partial cages (two adjacent
  gate_parents: 4            # tools moved together by 2 Q_cl + 0.3 and 3 Q_cl + 0.6 units),
  gate_verify: 12            # screen, verify, measure, until a cage is complete under every pose
  refine_shift: 1.0          # first round's step of a moved tool (units), halved each round
  refine_turn_deg: 10.0
  robust_candidates: 16      # rank_by=robust: best distinct cages measured under pose noise
  robust_screen: 96          # ... if none holds everywhere: more candidates coarse-labelled
  robust_verify: 16          #     under the poses, the best verified and measured
  robust_rounds: 2           # ... and refinement rounds for robustness
  max_label_calls: null      # hard cap on every labeller call; null: none
screen: coarse               # coarse (labeller on a coarse grid) | networks (needs models.*)
rank_by: robust              # robust (worst case over the perturbed poses first; a pose in
                             # collision fails) | quality (C_cage, lowest Q_cl, margin)
robustness_poses: 8          # perturbed object poses per proposal (±1 unit per axis, ±5°)
tool_kinds: null             # names among the dataset's kinds; null: all of them
n_tools: [3, 4]
time_limit_s: null           # optional wall-clock cap per object (the result says if it hit)
hold_trials: 10              # query=PATH: shake the best hold_top proposals this many times each
hold_top: 10                 # (Box2D, docs/physics.md): hold rate, re-ranked by robust hold, weak flagged;
                             # 0 trials: no shaking
hold_budget: 40              # trials of the whole race at most (null: no cap; docs/planning.md)
# Table 2's intervals (docs/acquisition.md): percentile bootstrap over the novel queries,
# seeded by [seed, BOOTSTRAP_STREAM]; paired differences of every two rows in `compare`.
n_resamples: 2000
confidence: 0.95
compare: [cage_top1, qcl_top1]   # columns of Table 2 (scoring.RATIO_COLUMNS); []: none

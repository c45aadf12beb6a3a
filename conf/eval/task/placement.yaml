# python eval.py task=placement (paper Sec. 8.1, Fig. 15): the last tool over a grid of
# placements beside n-1 fixed tools; predicted vs grid-labeller C_cage region and Q_cl.
_target_: cagelearn.evaluation.placement.PlacementTask
n_objects: 3      # novel (split) objects with a C_cage configuration of n_tools tools
skip_objects: 0   # of those (ranked by partial cages), pass over the first skip_objects
n_tools: 4        # tools of the base configuration; n_tools - 1 stay fixed
grid: 64          # placements per side (grid x grid per heatmap, over the whole workspace)
threshold: null     # p_cage threshold (absolute / relative); null: the best mean IoU on the tune_split heatmaps
tune_split: val     # whose placement heatmaps choose the threshold or fit the region model
tune_objects: 0     # tuning heatmaps (objects of tune_split); 0: none, the shipped region model
                    # (shipped networks only) or the calibrated threshold (absolute)
threshold_mode: expected_iou  # a logistic model of C_cage on p_cage, eps_col and predicted Q_cl (shipped,
                              # or fit on the tuning heatmaps): expected_iou: per heatmap the region of
                              # the highest expected IoU under it; fitted: its probability >= the best
                              # val threshold; absolute: p_cage >= threshold; relative: >= threshold x heatmap max
verify_budget: 256  # exact labels per heatmap that verify the predicted region (cagelearn.evaluation.
                    # verified_region: certified placements, no false positives); 0: none
repeats: 3        # timed runs per heatmap (median)
split: test       # where the objects come from

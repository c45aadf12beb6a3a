"""The paper's numbers for the ablations (Sec. 7), keyed like our runs."""

from __future__ import annotations

CAGE_RATIO_MSE: dict[tuple[str, float], float] = {
    ("multires", 0.05): 0.0758,
    ("multires", 0.10): 0.0634,
    ("multires", 0.15): 0.0973,
    ("multires", 0.20): 0.072,
    ("singleres", 0.10): 0.155,
}
"""Sec. 7.1 / Fig. 10: CageMaskNN test MSE (on 0/1) by (arch, training C_cage fraction)."""

MASK_OBJECTS_AUC_AP: dict[tuple[str, int | str], tuple[float, float]] = {
    ("pc_general", 1): (0.92, 0.88),
    ("pc_general", 10): (0.91, 0.88),
    ("pc_general", 100): (0.97, 0.92),
    ("pc_general", 1000): (1.00, 1.00),  # the paper's largest PC-general set
    ("pc_band", 1): (0.88, 0.83),
    ("pc_band", 10): (0.88, 0.84),
    ("pc_band", 100): (0.92, 0.89),
    ("pc_band", "all"): (1.00, 0.96),  # all 617 objects
}
"""Table 1: CageMaskNN (multires, 10 % C_cage) test (AUC, AP) by (dataset, training objects)."""

MASK_OBJECTS_LARGEST: dict[str, int | str] = {"pc_general": 1000, "pc_band": "all"}
"""The key of the paper's largest training set per dataset in :data:`MASK_OBJECTS_AUC_AP` (1000 of
PC-general's 3,049 objects; all 617 of PC-band's)."""

CLEARANCE_OBJECTS_FINDINGS = (
    "Paper, Fig. 12 (no numbers in the text): the MSE falls quickly as training objects are "
    "added; multi-res beats single-res on PC-general only from ~1000 objects on; on PC-band "
    "(617 objects) single-res is as good."
)

CLEARANCE_INTERVALS_FINDINGS = (
    "Paper, Fig. 13 (no numbers in the text): for the final CageClearanceNN the error is "
    "largest at low Q_cl."
)

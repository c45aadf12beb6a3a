"""CageMaskNN / CageClearanceNN: networks (paper Fig. 9) and their LightningModule."""

from cagelearn.models.lit import CageLitModule
from cagelearn.models.nets import (
    ARCHS,
    MultiResCageNet,
    SingleResCageNet,
    build_net,
    count_parameters,
)

__all__ = [
    "ARCHS",
    "CageLitModule",
    "MultiResCageNet",
    "SingleResCageNet",
    "build_net",
    "count_parameters",
]

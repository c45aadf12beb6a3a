"""Random shaking of caging tools (paper Sec. 8.3.1, Fig. 16): escape times, hold rates, and the
simulation's own error (the deepest overlap of bodies). docs/physics.md compares the engines.

* :mod:`~cagelearn.simulation.params`: :class:`ShakeParams`, the engines' travel bounds;
* :mod:`~cagelearn.simulation.engines`: Box2D (default) and pymunk behind one interface;
* :mod:`~cagelearn.simulation.contacts`: overlaps and the escape tests' geometry;
* :mod:`~cagelearn.simulation.trial`: one trial (:func:`shake_trial`);
* :mod:`~cagelearn.simulation.hold`: a configuration's hold rate.
"""

from cagelearn.simulation.contacts import (
    hull_vertices,
    object_centre,
    outside_hull,
    penetration,
    starts_inside,
)
from cagelearn.simulation.hold import HoldRate, hold_rate
from cagelearn.simulation.params import (
    ENGINES,
    ESCAPE_TESTS,
    RANDOM_STEPS,
    ShakeParams,
    physics_substeps,
)
from cagelearn.simulation.trial import (
    Scene,
    TrialRecord,
    escape_time,
    escape_times,
    shake_trial,
)

__all__ = [
    "ENGINES",
    "ESCAPE_TESTS",
    "RANDOM_STEPS",
    "HoldRate",
    "Scene",
    "ShakeParams",
    "TrialRecord",
    "escape_time",
    "escape_times",
    "hold_rate",
    "hull_vertices",
    "object_centre",
    "outside_hull",
    "penetration",
    "physics_substeps",
    "shake_trial",
    "starts_inside",
]

"""The limits of a scenario file: counts and magnitudes beyond which it is refused as absurd.

Documented in ``docs/scenarios.md`` (a test keeps the table equal to :data:`LIMITS`).
"""

from __future__ import annotations

import re

from terracover.expr import MAX_LENGTH
from terracover.simulate import MAX_GRID_CELLS, MAX_STEPS, MIN_MAX_EDGE_RATIO

__all__ = [
    "LABEL_PATTERN",
    "LIMITS",
    "MAX_COORDINATE",
    "MAX_COVARIANCE",
    "MAX_MEAN",
    "MAX_WEIGHT",
    "MIN_ARENA_SIDE",
    "MIN_MASS_FRACTION",
    "MIN_MAX_EDGE_RATIO",
    "MIN_SEPARATION",
    "MIN_SIGMA_RATIO",
    "MIN_TOLERANCE_RATIO",
    "NAME_PATTERN",
]

#: Counts beyond which a scenario is refused as absurd (documented in docs/scenarios.md).
LIMITS: dict[str, int] = {
    "robots": 100_000,
    "steps": MAX_STEPS,
    "terrains": 64,
    "regions": 256,  # in all terrains together
    "inequalities": 64,  # in one region
    "inequalities_total": 256,  # in all terrains together
    "boundary_curves": 256,  # pieces of terrain boundary on the geometry grid, all together
    "species": 64,
    "mixture_components": 256,
    "grid_cells": MAX_GRID_CELLS,
    "expression_length": MAX_LENGTH,
    "name_length": 64,
    "description_length": 10_000,
}

#: Largest absolute arena coordinate (m), Gaussian mean coordinate (m), covariance entry (m^2)
#: and mixture weight or uniform value.
MAX_COORDINATE = 1e6
MAX_MEAN = 1e9
MAX_COVARIANCE = 1e12
MAX_WEIGHT = 1e12
#: Smallest arena side (m).
MIN_ARENA_SIDE = 1e-3
#: Lower bounds relative to the arena's longer side L: geometry tolerance, the Gaussians'
#: standard deviations, and the quadrature's ``max_edge``.
MIN_TOLERANCE_RATIO = 1e-7
MIN_SIGMA_RATIO = 1e-3
#: A density whose mass in the arena is below this fraction of its total mass has "no mass".
MIN_MASS_FRACTION = 1e-12
#: Two robots closer than this (m) are "on top of each other".
MIN_SEPARATION = 1e-6

#: Species and terrain names: letters, digits, '_' and '-', starting with a letter or '_'.
NAME_PATTERN = r"^[A-Za-z_][A-Za-z0-9_-]{0,63}$"
#: Scenario names: 1-64 characters, no control characters, no space at either end.
LABEL_PATTERN = (
    r"^[^\s\u0000-\u001f\u007f](?:[^\u0000-\u001f\u007f]{0,62}[^\s\u0000-\u001f\u007f])?$"
)
NAME = re.compile(NAME_PATTERN)
LABEL = re.compile(LABEL_PATTERN)

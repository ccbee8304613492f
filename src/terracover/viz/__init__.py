"""Figures and animations of worlds, partitions and runs (the paper's Fig. 6 and Fig. 7).

Importing this package does not import matplotlib: every function imports it when called, so
that the numerics and a headless CLI stay light. Figures are drawn on Agg canvases and returned,
never shown.
"""

from __future__ import annotations

from terracover.viz.animate import (
    ANIMATION_FORMATS,
    MAX_FRAMES,
    animate,
    animation_file,
    frame_indices,
    require_video,
    video_available,
)
from terracover.viz.communication import plot_communication
from terracover.viz.figures import (
    SPECIES_COLORS,
    TERRAIN_COLORS,
    plot_cost,
    plot_final,
    plot_initial,
    plot_partition,
    plot_world,
    save_figures,
    species_colors,
    terrain_colors,
)

__all__ = [
    "ANIMATION_FORMATS",
    "MAX_FRAMES",
    "SPECIES_COLORS",
    "TERRAIN_COLORS",
    "animate",
    "animation_file",
    "frame_indices",
    "plot_communication",
    "plot_cost",
    "plot_final",
    "plot_initial",
    "plot_partition",
    "plot_world",
    "require_video",
    "save_figures",
    "species_colors",
    "terrain_colors",
    "video_available",
]

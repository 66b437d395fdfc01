"""Layer 4: metrics, plain functions of a :class:`~swarmband.sim.trajectory.Trajectory`.

The stable metric names (``band_fraction_final``, ``time_to_band``,
``min_separation``, ``min_separation_all``, ``collisions``, ``spacing_cv``,
``front_fraction``, ``center_lag``) are functions of the same name; :func:`all_metrics`
returns them all. Each function's docstring is its exact definition. Only robots active at
a step take part in that step's metrics.
"""

from swarmband.fields import ellipse_arc_length
from swarmband.metrics.band import (
    DEFAULT_THRESHOLD,
    band_fraction,
    band_fraction_final,
    in_band,
    settle_index,
    settled_steps,
    time_to_band,
    time_to_band_all,
)
from swarmband.metrics.center import center_lag, center_offset, centroid
from swarmband.metrics.line import path_crossings
from swarmband.metrics.respread import EVEN_CV, respread_time
from swarmband.metrics.separation import (
    Contact,
    collisions,
    contact_events,
    member_distances,
    min_separation,
    min_separation_all,
    separation_per_step,
)
from swarmband.metrics.spacing import (
    arc_coverage,
    arc_gap_ratio,
    arc_gaps_along,
    arc_positions,
    arc_spacing,
    final_arc_spacing,
    front_fraction,
    gap_stats,
    spacing_cv,
)
from swarmband.metrics.summary import METRIC_NAMES, all_metrics, surface_metrics

__all__ = [
    "DEFAULT_THRESHOLD",
    "EVEN_CV",
    "METRIC_NAMES",
    "Contact",
    "all_metrics",
    "arc_coverage",
    "arc_gap_ratio",
    "arc_gaps_along",
    "arc_positions",
    "arc_spacing",
    "band_fraction",
    "band_fraction_final",
    "center_lag",
    "center_offset",
    "centroid",
    "collisions",
    "contact_events",
    "ellipse_arc_length",
    "final_arc_spacing",
    "front_fraction",
    "gap_stats",
    "in_band",
    "member_distances",
    "min_separation",
    "min_separation_all",
    "path_crossings",
    "respread_time",
    "separation_per_step",
    "settle_index",
    "settled_steps",
    "spacing_cv",
    "surface_metrics",
    "time_to_band",
    "time_to_band_all",
]

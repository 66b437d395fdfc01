"""Layer 0: the paper's mathematics as pure, vectorised functions.

Every function takes NumPy arrays of positions ``[n, 2]`` (or anything that broadcasts to
it), keeps no state and does no I/O. Equation numbers ``(n)`` are those of Barnes, Fields &
Valavanis (2009); where the printed equation is wrong the docstring says so and names the
erratum in ``docs/errata.md``.
"""

from swarmband.fields.alphas import alpha_avoid, alpha_in, alpha_out, alpha_perp
from swarmband.fields.avoid import pairwise_avoidance, s_avoid, sparse_avoidance, tie_direction
from swarmband.fields.combined import combined_field, formation_field, line_field
from swarmband.fields.flow import Flow, flow_sign
from swarmband.fields.frame import (
    elliptic_distance,
    from_formation_frame,
    outward_normal,
    surface,
    surface_gradient,
    tangent,
    to_formation_frame,
    to_world_frame,
)
from swarmband.fields.limiting import n_perp, s_in, s_out, sgn, weight
from swarmband.fields.ops import sigmoid
from swarmband.fields.params import FieldParams
from swarmband.fields.perimeter import (
    arc_gaps,
    arc_positions_of,
    avoid_bound,
    ellipse_arc_length,
    ellipse_perimeter,
    ellipse_perimeter_exact,
)

__all__ = [
    "FieldParams",
    "Flow",
    "alpha_avoid",
    "alpha_in",
    "alpha_out",
    "alpha_perp",
    "arc_gaps",
    "arc_positions_of",
    "avoid_bound",
    "combined_field",
    "ellipse_arc_length",
    "ellipse_perimeter",
    "ellipse_perimeter_exact",
    "elliptic_distance",
    "flow_sign",
    "formation_field",
    "from_formation_frame",
    "line_field",
    "n_perp",
    "outward_normal",
    "pairwise_avoidance",
    "s_avoid",
    "s_in",
    "s_out",
    "sgn",
    "sigmoid",
    "sparse_avoidance",
    "surface",
    "surface_gradient",
    "tangent",
    "tie_direction",
    "to_formation_frame",
    "to_world_frame",
    "weight",
]

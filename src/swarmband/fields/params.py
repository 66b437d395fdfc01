"""The plain numbers the field functions need, derived once per formation."""

from __future__ import annotations

from typing import NamedTuple


class FieldParams(NamedTuple):
    """Derived constants of one formation, in the formation's own frame.

    Built by ``swarmband.formations.Formation.field_params()``; kept as plain floats so that
    layer 0 depends on nothing above it.
    """

    R_star: float
    gamma: float
    dR_in: float
    dR_out: float
    alpha_in: float
    alpha_out: float
    alpha_perp_in: float
    alpha_perp_out: float
    dR_avoid: float
    alpha_avoid: float
    kappa: float

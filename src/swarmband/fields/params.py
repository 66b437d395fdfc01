"""The plain numbers the field functions need, derived once per formation."""

from __future__ import annotations

from typing import NamedTuple, TypeAlias

import numpy as np
import numpy.typing as npt

# A constant, or one per robot (``[n]``) when robots steer to different formations.
Value: TypeAlias = float | npt.NDArray[np.float64]


class FieldParams(NamedTuple):
    """Derived constants of one formation, in the formation's own frame.

    Built by ``swarmband.formations.Formation.field_params()``; kept as plain numbers so that
    layer 0 depends on nothing above it. Each is a float, or an ``[n]`` array when every
    robot has its own formation (members that know different swarm sizes, leader-follower).
    """

    R_star: Value
    gamma: Value
    dR_in: Value
    dR_out: Value
    alpha_in: Value
    alpha_out: Value
    alpha_perp_in: Value
    alpha_perp_out: Value
    dR_avoid: Value
    alpha_avoid: Value
    kappa: Value


class BandTerms(NamedTuple):
    """The constants the field terms (23), (30) read by name (``fields.combined``), derived
    from :class:`FieldParams` and the N_perp multiplier: ``r_in = R* - dR_in``,
    ``r_out = R* + dR_out``, ``flow_perp = flow * perp``. The kernels pass their own record
    with the same names (``kernels._core.FormationTerms``)."""

    alpha_in: Value
    r_in: Value
    alpha_out: Value
    r_out: Value
    R_star: Value
    alpha_perp_in: Value
    alpha_perp_out: Value
    flow_perp: Value

"""Section V-A's rule for the band flow: N_perp "is utilized until the robots are equally
dispersed, and then, it is turned off to leave the robots in a static formation".

``[formation] perp_until = "dispersed"`` switches N_perp off at the first step at which
:func:`equally_dispersed` holds, and keeps it off. The paper states the rule, not its test;
this one asks for what its words do: every active robot in the band, and the arc-length gaps
between neighbours along the R* ellipse even to a coefficient of variation of
:data:`DISPERSED_CV` (on an arc, the gaps between its robots: its open side is no gap).
"""

from __future__ import annotations

import numpy as np

from swarmband.fields import arc_gaps, arc_positions_of, elliptic_distance, to_formation_frame
from swarmband.fields._types import ArrayLike
from swarmband.formations import Formation

__all__ = ["DISPERSED", "DISPERSED_CV", "equally_dispersed"]

#: The value of ``perp_until`` that asks for the rule.
DISPERSED = "dispersed"

#: How even the gaps must be: their std / mean (the matrix of docs/reproduction.md judges a
#: spread by the same 0.1).
DISPERSED_CV = 0.1


def equally_dispersed(
    p: ArrayLike, formation: Formation, center: ArrayLike, heading: float,
    cv: float = DISPERSED_CV,
) -> bool:  # fmt: skip
    """Whether the robots at ``p`` ``[m, 2]`` (world frame) are all in the band of
    ``formation`` placed at ``center`` / ``heading`` and their gaps along its R* ellipse have
    ``std / mean <= cv``. False for no robot; one robot in the band is dispersed."""
    pts = np.asarray(p, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        return False
    f = formation
    pf = to_formation_frame(pts, center, heading)
    r = elliptic_distance(pf, f.gamma)
    if not bool(np.all((r >= f.R_in) & (r <= f.R_out))):
        return False
    gaps = arc_gaps(*arc_positions_of(pf, f.R_star, f.gamma))
    if f.shape == "arc" and gaps.size:
        gaps = np.sort(gaps)[:-1]
    if gaps.size < 2:
        return True
    mean = float(gaps.mean())
    return mean > 0.0 and float(gaps.std()) / mean <= cv

"""The slopes of the limiting functions: (18), (19), (22), (27)."""

from __future__ import annotations

import math


def alpha_in(dR_in: float, epsilon: float) -> float:
    """alpha_in of (18): ``ln((1 - eps) / eps) / dR_in``, so that S_in(R*) = eps."""
    return math.log((1.0 - epsilon) / epsilon) / dR_in


def alpha_out(dR_out: float, epsilon: float) -> float:
    """alpha_out of (19): ``ln((1 - eps) / eps) / dR_out``, so that S_out(R*) = eps."""
    return math.log((1.0 - epsilon) / epsilon) / dR_out


def alpha_perp(dR: float, epsilon: float) -> float:
    """alpha_perp of (22): ``-ln(eps) / dR^2``, so that N_perp(R* +- dR) = eps.

    The paper gives it for dR_in = dR_out only; swarmband applies it to each side with that
    side's dR (erratum E5).
    """
    return -math.log(epsilon) / (dR * dR)


def alpha_avoid(dR_avoid: float, kappa: float, epsilon: float) -> float:
    """alpha_avoid of (27): ``ln((kappa - eps) / eps) / dR_avoid``.

    Positive only for kappa > 2 eps. With the corrected S_avoid of (25) it makes the
    repulsion kappa / 2 at dR_avoid and eps at 2 dR_avoid (erratum E6).
    """
    return math.log((kappa - epsilon) / epsilon) / dR_avoid

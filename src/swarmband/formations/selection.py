"""Parameter selection (Section IV): the dispersion bound (29) and a complete proposal."""

from __future__ import annotations

import math
import warnings
from typing import Literal

from swarmband.errors import InvalidInput
from swarmband.fields import ellipse_perimeter
from swarmband.formations.formation import Formation, robot_count
from swarmband.formations.shapes import arc, circle, ellipse, line


class DispersionWarning(UserWarning):
    """dR_avoid is above the corrected bound (29): the robots cannot spread evenly."""


def check_dispersion(formation: Formation, n_robots: int, *, stacklevel: int = 2) -> bool:
    """Warn when dR_avoid exceeds the corrected bound (29) for N robots.

    Returns:
        True when dR_avoid is within the bound (or the shape is a line, which (29) does not
        govern).
    """
    n_robots = robot_count(n_robots)
    if formation.shape in ("line", "leader_follower_line"):
        return True
    bound = formation.dR_avoid_max(n_robots)
    if formation.dR_avoid > bound:
        warnings.warn(
            f"dR_avoid = {formation.dR_avoid:g} m is above the bound (29) for {n_robots} robots: "
            f"perimeter / N = {bound:.3g} m; the robots cannot spread evenly",
            DispersionWarning,
            stacklevel=stacklevel,
        )
        return False
    return True


# Fraction of the bound (29) that proposals use: close to it, so the repulsion reaches the
# neighbours on both sides and spreads the robots evenly, with a margin so N still fit.
_FILL = 0.9


def propose(
    n_robots: int,
    shape: Literal["ellipse", "circle", "arc", "line"] = "ellipse",
    vehicle_radius: float = 0.3,
    R_star: float | None = None,
    gamma: float = 0.5,
    epsilon: float = 1e-3,
    kappa: float = 1.0,
) -> Formation:
    """Propose a complete parameter set for N robots of a given size (Section IV).

    Spacing: at least ``8 vehicle_radius`` (four vehicle widths), so that the repulsion,
    half-strength at dR_avoid, keeps bodies apart. The band half-widths are 10 % of R*
    but at least four vehicle radii. Ellipse and circle take dR_avoid at 90 % of the bound
    (29) for even dispersion; an arc at 90 % of half of it, so that about half of the
    perimeter stays empty (Section IV-B); a line is a skinny ellipse of length
    ``1.25 N spacing`` and width four vehicle widths.

    Args:
        n_robots: N >= 1.
        shape: the formation.
        vehicle_radius: robot radius in metres (> 0).
        R_star: semi-axis A; chosen from N and the spacing when None.
        gamma: B / A for an ellipse (a circle uses 1).
        epsilon, kappa: as in :class:`Formation`.

    Raises:
        InvalidInput (a ValueError): N not an integer >= 1, a non-positive size, or an R*
            too small for N robots.
    """
    n_robots = robot_count(n_robots)
    if not (math.isfinite(vehicle_radius) and vehicle_radius > 0):
        raise InvalidInput(
            f"vehicle_radius = {vehicle_radius!r} is not allowed: must be > 0 (metres)"
        )
    if shape not in ("ellipse", "circle", "arc", "line"):
        raise InvalidInput(
            f"shape = {shape!r} is not allowed: must be 'ellipse', 'circle', 'arc' or 'line'"
        )
    spacing = 8.0 * vehicle_radius
    if shape == "line":
        length = 1.25 * n_robots * spacing if R_star is None else 2.0 * R_star
        need = n_robots * spacing / _FILL
        if length < need * (1.0 - 1e-9):
            raise InvalidInput(
                f"R_star = {length / 2:g} m is too small for {n_robots} robots "
                f"of radius {vehicle_radius:g} m in a line: must be >= {need / 2:.3g} m"
            )
        return line(
            length=length,
            width=8.0 * vehicle_radius,
            dR_avoid=_FILL * length / n_robots,
            epsilon=epsilon,
            kappa=kappa,
        )
    g = 1.0 if shape == "circle" else gamma
    share = 2.0 if shape == "arc" else 1.0  # an arc fills about half of the perimeter
    unit = ellipse_perimeter(1.0, g)  # perimeter of the ellipse with A = 1
    if R_star is None:
        R_star = share * n_robots * spacing / (_FILL * unit)
    dR_avoid = _FILL * unit * R_star / (share * n_robots)
    if dR_avoid < spacing * (1.0 - 1e-9):  # (round-off when R* was derived from the spacing)
        need = share * n_robots * spacing / (_FILL * unit)
        raise InvalidInput(
            f"R_star = {R_star:g} m is too small for {n_robots} robots "
            f"of radius {vehicle_radius:g} m "
            f"in a {shape}: must be >= {need:.3g} m"
        )
    band = min(max(0.1 * R_star, 4.0 * vehicle_radius), 0.5 * R_star)
    common = dict(dR_in=band, dR_out=band, dR_avoid=dR_avoid, epsilon=epsilon, kappa=kappa)
    if shape == "circle":
        return circle(R_star=R_star, **common)
    if shape == "arc":
        return arc(R_star=R_star, gamma=g, **common)
    return ellipse(R_star=R_star, gamma=g, **common)

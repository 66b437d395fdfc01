"""Constructors for the formation shapes of Section IV: ellipse, circle, arc/wedge, line."""

from __future__ import annotations

from typing import Any

from swarmband.formations.formation import Formation


def ellipse(
    R_star: float, gamma: float, dR_in: float, dR_out: float, dR_avoid: float, **kw: Any
) -> Formation:
    """An ellipse (Section IV-A): semi-axes R* along the heading and gamma R* across it."""
    return Formation(
        shape="ellipse",
        R_star=R_star,
        gamma=gamma,
        dR_in=dR_in,
        dR_out=dR_out,
        dR_avoid=dR_avoid,
        **kw,
    )


def circle(R_star: float, dR_in: float, dR_out: float, dR_avoid: float, **kw: Any) -> Formation:
    """A circle: the ellipse with gamma = 1 (Section IV-A)."""
    return Formation(
        shape="circle",
        R_star=R_star,
        gamma=1.0,
        dR_in=dR_in,
        dR_out=dR_out,
        dR_avoid=dR_avoid,
        **kw,
    )


def arc(
    R_star: float,
    dR_avoid: float,
    dR_in: float = 2.0,
    dR_out: float = 2.0,
    gamma: float = 1.0,
    **kw: Any,
) -> Formation:
    """An arc or wedge (Section IV-B): an ellipse large for the swarm, with the band flow on.

    The N_perp/SGN flow gathers the robots at the front (+x) of the formation; choose R* and
    dR_avoid so that about half the perimeter stays empty (see ``propose``).
    """
    return Formation(
        shape="arc", R_star=R_star, gamma=gamma, dR_in=dR_in, dR_out=dR_out, dR_avoid=dR_avoid, **kw
    )


def line(
    length: float, width: float, dR_avoid: float, dR_out: float | None = None, **kw: Any
) -> Formation:
    """A line as a skinny ellipse (Section IV-C, field (30)).

    Args:
        length: 2A, the line's length in metres, along the heading.
        width: 2B, how wide the line may be.
        dR_avoid: the members' spacing along the line.
        dR_out: outer margin of the band in elliptic-distance metres; 10 % of A by default.
    """
    R_star = length / 2.0
    margin = 0.1 * R_star if dR_out is None else dR_out
    return Formation(
        shape="line",
        R_star=R_star,
        gamma=width / length,
        dR_in=margin,
        dR_out=margin,
        dR_avoid=dR_avoid,
        **kw,
    )

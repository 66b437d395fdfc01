"""Where the robots sit on the formation: arc-length spacing and front fraction.

Each robot is projected onto the R* ellipse of the step's formation by its elliptic angle
``theta = atan2(y / gamma, x)`` in the formation frame (the point ``(A cos theta,
B sin theta)``, ``A = R*``, ``B = gamma R*``, is where the ray of constant theta in the
scaled coordinates ``(x, y / gamma)`` meets the ellipse). Its arc-length parameter s is the
length of the ellipse from the front point ``(A, 0)`` counter-clockwise to that point,
``0 <= s < P`` with P the perimeter, computed exactly with the incomplete elliptic integral
of the second kind.

With several surfaces (5) each metric is taken on every surface's robots against that
surface and the worst is kept (``front_fraction``: the robots' mean).
"""

from __future__ import annotations

import numpy as np

from swarmband.fields import arc_gaps, arc_positions_of
from swarmband.metrics._common import (
    NAN,
    FloatArray,
    frame_at,
    per_surface,
    robot_mean,
    step_index,
    worst_max,
    worst_min,
)
from swarmband.sim.trajectory import Trajectory


def arc_positions(traj: Trajectory, step: int = -1) -> tuple[FloatArray, float]:
    """``(s, P)``: the arc-length parameters ``s`` (``[m]``, metres, in ``[0, P)``, unsorted,
    in robot order) of the robots active at ``step`` projected on that step's R* ellipse,
    and the ellipse's perimeter P. Robots with non-finite positions are left out."""
    k = step_index(traj, step)
    f = traj.formation
    pf = frame_at(traj, k)
    keep = np.asarray(traj.active[k], dtype=np.bool_) & np.isfinite(pf).all(axis=-1)
    return arc_positions_of(pf[keep], float(f["R_star"][k]), float(f["gamma"][k]))


def arc_spacing(traj: Trajectory, step: int = -1) -> FloatArray:
    """``[m]`` arc-length gaps (metres) between consecutive active robots along the R*
    ellipse at ``step``, in order around the ellipse.

    With ``s_(1) <= ... <= s_(m)`` the sorted arc-length parameters (:func:`arc_positions`),
    the gaps are ``s_(2) - s_(1), ..., s_(m) - s_(m-1)`` and the wrap-around gap
    ``P - s_(m) + s_(1)``; they sum to P. Empty for fewer than two robots.
    """
    return arc_gaps(*arc_positions(traj, step))


def final_arc_spacing(traj: Trajectory) -> FloatArray:
    """:func:`arc_spacing` at the last recorded step."""
    return arc_spacing(traj, -1)


def _two_gaps(traj: Trajectory, step: int) -> FloatArray | None:
    """:func:`arc_spacing` at ``step`` where it has two gaps or more (two active robots),
    else None (an empty trajectory too): the metrics of the gaps are NaN there."""
    if traj.n_steps == 0:
        return None
    gaps = arc_spacing(traj, step)
    return gaps if gaps.size >= 2 else None


@per_surface(worst_max)
def spacing_cv(traj: Trajectory, step: int = -1) -> float:
    """``spacing_cv``: coefficient of variation of the arc-length gaps at ``step`` (default:
    the end), ``std(gaps) / mean(gaps)`` with the population standard deviation (ddof = 0)
    of :func:`arc_spacing`.

    0 means perfectly even spacing; m robots at one point give ``sqrt(m - 1)``. NaN with
    fewer than two active robots, a zero perimeter or an empty trajectory.
    """
    gaps = _two_gaps(traj, step)
    if gaps is None:
        return NAN
    mean = float(gaps.mean())
    return float(gaps.std() / mean) if mean > 0.0 else NAN


def gap_stats(traj: Trajectory, step: int = -1) -> dict[str, float]:
    """Summary of :func:`arc_spacing` at ``step``: ``n`` (robots), ``perimeter``,
    ``ideal`` (= perimeter / n, the even gap, compare with dR_avoid and the bound (29)),
    ``mean``, ``std``, ``min``, ``max`` (metres) and ``cv`` (= :func:`spacing_cv`).
    NaN entries where there are fewer than two robots."""
    s, P = arc_positions(traj, step)
    gaps = arc_spacing(traj, step)
    n = int(s.size)
    out = {"n": float(n), "perimeter": P, "ideal": P / n if n else NAN}
    if gaps.size < 2:
        out.update(mean=NAN, std=NAN, min=NAN, max=NAN, cv=NAN)
        return out
    mean = float(gaps.mean())
    std = float(gaps.std())
    out.update(
        mean=mean,
        std=std,
        min=float(gaps.min()),
        max=float(gaps.max()),
        cv=std / mean if mean > 0.0 else NAN,
    )
    return out


@per_surface(robot_mean)
def front_fraction(traj: Trajectory, step: int = -1) -> float:
    """``front_fraction``: fraction of the robots active at ``step`` (default: the end) with
    ``x > 0`` (strictly) in that step's formation frame ``R(-phi) (p - c)``, i.e. ahead of
    the centre along the formation's heading. Arcs aim for 1, an even ellipse gives about
    1/2. NaN when no robot is active or the trajectory is empty."""
    if traj.n_steps == 0:
        return NAN
    k = step_index(traj, step)
    act = np.asarray(traj.active[k], dtype=np.bool_)
    if not act.any():
        return NAN
    x = frame_at(traj, k)[:, 0]
    return float(np.count_nonzero(act & (x > 0.0)) / np.count_nonzero(act))


def arc_gaps_along(traj: Trajectory, step: int = -1) -> FloatArray:
    """The gaps of :func:`arc_spacing` at ``step`` less the largest one (an arc's empty
    stretch), in order around the ellipse from the robot after that stretch."""
    gaps = arc_spacing(traj, step)
    if gaps.size < 2:
        return np.zeros(0)
    k = int(np.argmax(gaps))
    return np.asarray(np.roll(gaps, -(k + 1))[:-1], dtype=np.float64)


@per_surface(worst_max)
def arc_gap_ratio(traj: Trajectory, step: int = -1) -> float:
    """``arc_gap_ratio``: the largest over the smallest of :func:`arc_gaps_along` at ``step``
    (default: the end), 1 for evenly spaced robots along an arc. NaN with fewer than three
    active robots, or when two of them sit at one point."""
    if traj.n_steps == 0:
        return NAN
    g = arc_gaps_along(traj, step)
    if g.size < 2 or float(g.min()) <= 0.0:
        return NAN
    return float(g.max() / g.min())


@per_surface(worst_min)
def arc_coverage(traj: Trajectory, step: int = -1) -> float:
    """``arc_coverage``: the share of the perimeter from the first robot to the last along the
    ellipse, ``1 - largest gap / P``, at ``step`` (default: the end). An arc's
    ``arc_fraction`` is what it aims for; evenly spaced robots all round give ``1 - 1/N``.
    NaN with fewer than two active robots."""
    gaps = _two_gaps(traj, step)
    if gaps is None:
        return NAN
    P = float(gaps.sum())
    return float(1.0 - gaps.max() / P) if P > 0 else NAN

"""The metrics of the even-spacing goals: all in the band, arcs' gaps and cover, re-spreading."""

from __future__ import annotations

import math

import numpy as np

import swarmband.metrics as M
from test_metrics import make_traj

R = 10.0


def circle(angles_deg: np.ndarray, r: float = R) -> np.ndarray:
    a = np.radians(angles_deg)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)


def test_arc_gap_ratio_and_coverage_of_an_even_half_circle() -> None:
    pos = circle(np.linspace(-90.0, 90.0, 7))  # 7 robots over half the circle, 30 deg apart
    tr = make_traj(pos, R_star=R, gamma=1.0)
    assert math.isclose(M.arc_gap_ratio(tr), 1.0, rel_tol=1e-9)
    assert math.isclose(M.arc_coverage(tr), 0.5, rel_tol=1e-9)
    np.testing.assert_allclose(M.arc_gaps_along(tr), 2 * np.pi * R / 12, rtol=1e-9)
    # one robot moved 10 deg: its two gaps are 20 and 40 deg
    uneven = make_traj(circle(np.array([-90, -60, -30, 10, 30, 60, 90.0])), R_star=R, gamma=1.0)
    assert math.isclose(M.arc_gap_ratio(uneven), 2.0, rel_tol=1e-9)
    # evenly round the whole circle: every gap is equal and the cover is 1 - 1/N
    ring = make_traj(circle(np.arange(8) * 45.0), R_star=R, gamma=1.0)
    assert math.isclose(M.arc_coverage(ring), 1 - 1 / 8, rel_tol=1e-9)


def test_time_to_band_all_waits_for_the_last_robot() -> None:
    on = circle(np.arange(20) * 18.0)
    steps = np.repeat(on[None], 4, axis=0)
    steps[:2, 0] *= 2.0  # robot 0 outside the band for the first two steps
    tr = make_traj(steps, R_star=R, gamma=1.0)
    assert M.time_to_band(tr) == 0.0  # 19 of 20 is 95 %
    assert M.time_to_band_all(tr) == 1.0  # t = 0.5 s per step
    steps[-1, 0] *= 2.0
    assert math.isnan(M.time_to_band_all(make_traj(steps, R_star=R, gamma=1.0)))


def test_respread_time_after_a_failure() -> None:
    even6 = circle(np.arange(6) * 60.0)
    T = 6
    pos = np.repeat(even6[None], T, axis=0)
    act = np.ones((T, 6), dtype=bool)
    act[2:, 5] = False  # robot 5 fails at step 2 (t = 1 s): a hole of 120 deg
    pos[4:, :5] = circle(np.arange(5) * 72.0)  # evenly spread again at step 4 (t = 2 s)
    tr = make_traj(pos, active=act, R_star=R, gamma=1.0)
    assert M.respread_time(tr) == 1.0
    # never spread again: NaN; no change at all: 0
    pos[4:, :5] = even6[:5]
    assert math.isnan(M.respread_time(make_traj(pos, active=act, R_star=R, gamma=1.0)))
    assert M.respread_time(make_traj(np.repeat(even6[None], 3, axis=0), R_star=R, gamma=1.0)) == 0.0

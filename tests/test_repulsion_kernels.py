"""The compiled pair sums the general compiled step uses, against ``fields.pairwise_avoidance``.

``kernels.repulsion`` (the robots among themselves, one set of S_avoid constants, all pairs
or the cell list) and ``kernels.table_repulsion`` (each robot its own picture, per-robot
constants): float64, equal to the reference to 1e-9 relative, including robots at the very
same point (E23) and pairs exactly at the sensing radius.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmband.control.sensing import sense_mask
from swarmband.fields import pairwise_avoidance
from swarmband.kernels import EngineWorkspace, repulsion, table_repulsion, table_repulsion_serial

CONSTANTS = st.tuples(
    st.floats(0.2, 5.0), st.floats(0.5, 8.0), st.floats(0.1, 3.0)
)  # alpha_avoid, dR_avoid, kappa


def _close(a: np.ndarray, b: np.ndarray) -> None:
    scale = max(1.0, float(np.abs(b).max(initial=0.0)))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale)


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(2, 90),
    seed=st.integers(0, 2**31 - 1),
    constants=CONSTANTS,
    radius=st.sampled_from([3.0, 7.5, np.inf]),
    search=st.sampled_from(["dense", "cells"]),
)
def test_repulsion_is_the_reference_among_the_robots(
    n: int, seed: int, constants: tuple[float, float, float], radius: float, search: str
) -> None:
    if search == "cells" and not np.isfinite(radius):
        search = "dense"
    rng = np.random.default_rng(seed)
    p = rng.uniform(-10.0, 10.0, (n, 2))
    p[1] = p[0]  # two robots at the very same point
    if np.isfinite(radius):
        p[-1] = p[0] + np.array([radius, 0.0])  # a pair exactly at the sensing radius
    ids = rng.permutation(10 * n)[:n]
    a, r, k = constants
    got = repulsion(p, alpha_avoid=a, dR_avoid=r, kappa=k, sensing_radius=radius, ids=ids,
                    search=search)  # type: ignore[arg-type]
    want = pairwise_avoidance(p, p, sense_mask(p, radius), a, r, k, p_ids=ids, q_ids=ids)
    _close(got, want)


def test_repulsion_keeps_its_workspace_and_follows_new_positions() -> None:
    rng = np.random.default_rng(0)
    ws = EngineWorkspace()
    kw = {"alpha_avoid": 1.2, "dR_avoid": 3.0, "kappa": 1.0, "sensing_radius": 6.0,
          "search": "cells", "workspace": ws}
    p = rng.uniform(-30.0, 30.0, (200, 2))
    first = repulsion(p, **kw)  # type: ignore[arg-type]
    kept = ws.swarm
    moved = p + rng.normal(0.0, 0.5, p.shape)
    second = repulsion(moved, **kw)  # type: ignore[arg-type]
    assert ws.swarm is kept
    _close(second, pairwise_avoidance(moved, moved, sense_mask(moved, 6.0), 1.2, 3.0, 1.0))
    assert np.abs(second - first).max() > 1e-3


@pytest.mark.parametrize("run", [table_repulsion, table_repulsion_serial])
@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 2**31 - 1))
def test_table_repulsion_is_the_reference_over_what_each_robot_heard(
    run: object, n: int, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-8.0, 8.0, (n, 2))
    q = p[None, :, :] + rng.normal(0.0, 1.0, (n, n, 2))  # stale, different per receiver
    q[0, -1] = p[0]  # robot 0 believes robot n - 1 is where it is itself
    mask = rng.random((n, n)) < 0.7
    np.fill_diagonal(mask, False)
    alpha = rng.uniform(0.3, 3.0, n)
    dR = rng.uniform(1.0, 6.0, n)
    kappa = rng.uniform(0.2, 2.0, n)
    ox, oy = np.empty(n), np.empty(n)
    run(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),  # type: ignore[operator]
        np.ascontiguousarray(q[..., 0]), np.ascontiguousarray(q[..., 1]), mask, alpha, dR,
        kappa, ox, oy)
    want = pairwise_avoidance(p, q, mask, alpha, dR, kappa)
    _close(np.stack([ox, oy], axis=-1), want)


def test_repulsion_rejects_a_wrong_shape() -> None:
    with pytest.raises(ValueError, match=r"\[n, 2\]"):
        repulsion(np.zeros((3, 3)), alpha_avoid=1.0, dR_avoid=1.0, kappa=1.0)

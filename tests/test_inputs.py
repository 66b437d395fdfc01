"""Layer 2 (swarmband.control): the public functions check their inputs, never guess a shape.

One test per defect that used to pass silently (a ``[4, 3]`` array read as six robots, a
transposed swarm scrambled, NaN positions giving NaN vectors, a negative sensing radius), then
a Hypothesis property over random good and bad inputs: every call either returns a finite
array of the documented shape or raises ``ValueError``, and it raises exactly where an input
breaks the documented contract.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import swarmband as sb
from swarmband.control import robot_velocity, sense, swarm_velocity, within

pytestmark = pytest.mark.filterwarnings("error")

F = sb.get_preset("paper-ellipse").formation
LIMIT = 1e9  # metres: the largest allowed |coordinate|


def one_line(e: pytest.ExceptionInfo[ValueError]) -> str:
    msg = str(e.value)
    assert "\n" not in msg
    return msg


# --- the defects, one test each ---------------------------------------------------------------


def test_three_columns_are_not_read_as_six_robots() -> None:
    with pytest.raises(ValueError, match=re.escape("positions must have shape [n, 2], got (4, 3)")):
        swarm_velocity(np.ones((4, 3)), F)


def test_a_transposed_swarm_is_refused() -> None:
    """``[2, 10]`` (x row, y row) used to become 10 robots with scrambled coordinates."""
    p = np.random.default_rng(0).uniform(-30, 30, (10, 2))
    with pytest.raises(ValueError, match=re.escape("got (2, 10)")):
        swarm_velocity(p.T, F)
    with pytest.raises(ValueError, match=re.escape("got (2, 10)")):
        sense(p.T, 20.0)


def test_a_three_dimensional_array_is_refused() -> None:
    """``[5, 2, 2]`` used to become 10 robots."""
    msg = "positions must have shape [n, 2], got (5, 2, 2)"
    with pytest.raises(ValueError, match=re.escape(msg)):
        swarm_velocity(np.zeros((5, 2, 2)), F)


def test_neighbours_with_three_columns_are_refused() -> None:
    """Neighbours ``[2, 3]`` used to be read as three neighbours."""
    with pytest.raises(ValueError, match=re.escape("neighbours must have shape [m, 2]")) as e:
        robot_velocity([30.0, 0.0], np.ones((2, 3)), F)
    assert "(2, 3)" in one_line(e)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_positions_are_refused(bad: float) -> None:
    """NaN or infinite positions used to give NaN vectors silently."""
    p = np.array([[1.0, 2.0], [3.0, bad]])
    with pytest.raises(ValueError, match="positions must be finite") as e:
        swarm_velocity(p, F)
    assert "row 1" in one_line(e)
    with pytest.raises(ValueError, match="position must be finite"):
        robot_velocity([bad, 0.0], [], F)
    with pytest.raises(ValueError, match="neighbours must be finite"):
        robot_velocity([0.0, 0.0], p, F)
    with pytest.raises(ValueError, match="obstacles must be finite"):
        swarm_velocity(p[:1], F, obstacles=p)
    with pytest.raises(ValueError, match="positions must be finite"):
        sense(p, 10.0)


def test_coordinates_beyond_1e9_m_are_refused() -> None:
    ok = swarm_velocity([[LIMIT, -LIMIT]], F)
    assert np.all(np.isfinite(ok))
    with pytest.raises(ValueError, match=r"at most 1e\+09 m"):
        swarm_velocity([[2e9, 0.0]], F)


@pytest.mark.parametrize("radius", [-1.0, 0.0, math.nan, -math.inf])
def test_a_sensing_radius_must_be_positive(radius: float) -> None:
    """``sensing_radius = -1`` or NaN used to be accepted (and sense nobody)."""
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(ValueError, match="sensing_radius must be > 0") as e:
        swarm_velocity(p, F, sensing_radius=radius)
    assert repr(radius) in one_line(e)
    with pytest.raises(ValueError, match="sensing_radius must be > 0"):
        robot_velocity(p[0], p[1:], F, sensing_radius=radius)
    with pytest.raises(ValueError, match="radius must be > 0"):
        sense(p, radius)
    with pytest.raises(ValueError, match="radius must be > 0"):
        within(p[0], p, radius)


def test_an_infinite_sensing_radius_sees_everyone() -> None:
    p = np.array([[0.0, 0.0], [1e8, 0.0]])
    assert sense(p, math.inf).sum() == 2


def test_active_and_perp_must_have_one_entry_per_robot() -> None:
    p = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    with pytest.raises(ValueError, match=re.escape("active must have shape [n] = [3]")):
        swarm_velocity(p, F, active=[True, False])
    with pytest.raises(ValueError, match="active must be booleans"):
        swarm_velocity(p, F, active=[0.5, 1.0, 0.0])
    with pytest.raises(ValueError, match="perp must be"):
        swarm_velocity(p, F, perp=[1.0, 0.0])
    with pytest.raises(ValueError, match="perp must be"):
        swarm_velocity(p, F, perp=2.0)
    # integer 0/1 switches and per-robot perp weights are fine
    v = swarm_velocity(p, F, active=[1, 0, 1], perp=[1.0, 0.5, 0.0])
    assert v.shape == (3, 2) and np.array_equal(v[1], [0.0, 0.0])


def test_formation_and_flow_are_checked() -> None:
    with pytest.raises(ValueError, match=r"formation must be a swarmband\.Formation, got dict"):
        swarm_velocity([[0.0, 0.0]], {"R_star": 10.0})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="flow = 'up' is not allowed"):
        robot_velocity([0.0, 0.0], [], F, flow="up")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"flow = 1\.0 is not allowed"):
        swarm_velocity([[0.0, 0.0]], F, flow=1.0)  # type: ignore[arg-type]


def test_empty_neighbour_lists_and_empty_swarms_are_fine() -> None:
    a = robot_velocity([30.0, 0.0], [], F)
    b = robot_velocity([30.0, 0.0], np.zeros((0, 2)), F, obstacles=[])
    np.testing.assert_array_equal(a, b)
    assert swarm_velocity(np.zeros((0, 2)), F).shape == (0, 2)
    assert sense(np.zeros((0, 2)), 5.0).shape == (0, 0)
    assert within([0.0, 0.0], [], 5.0).shape == (0, 2)
    with pytest.raises(ValueError, match=re.escape("positions must have shape [n, 2], got (0,)")):
        swarm_velocity([], F)


def test_a_single_position_must_be_a_point() -> None:
    with pytest.raises(ValueError, match=re.escape("position must have shape [2], got (1, 2)")):
        robot_velocity([[1.0, 2.0]], [], F)
    with pytest.raises(ValueError, match=re.escape("position must have shape [2], got (3,)")):
        within([1.0, 2.0, 3.0], [], 1.0)


def test_strings_and_ragged_lists_are_value_errors() -> None:
    with pytest.raises(ValueError, match="positions must be"):
        swarm_velocity([[1.0, 2.0], [3.0]], F)
    with pytest.raises(ValueError, match="dtype <U"):
        swarm_velocity([["a", "b"]], F)
    with pytest.raises(ValueError, match="sensing_radius must be a number"):
        swarm_velocity([[0.0, 0.0]], F, sensing_radius="10")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="sensing_radius must be a number"):
        swarm_velocity([[0.0, 0.0]], F, sensing_radius=True)


def test_ids_are_checked() -> None:
    nb = np.array([[1.0, 0.0], [0.0, 1.0]])
    with pytest.raises(ValueError, match="neighbour_ids needs robot_id"):
        robot_velocity([0.0, 0.0], nb, F, neighbour_ids=[1, 2])
    with pytest.raises(ValueError, match="robot_id needs neighbour_ids"):
        robot_velocity([0.0, 0.0], nb, F, robot_id=0)
    with pytest.raises(ValueError, match=re.escape("neighbour_ids must have shape [m] = [2]")):
        robot_velocity([0.0, 0.0], nb, F, robot_id=0, neighbour_ids=[1])
    with pytest.raises(ValueError, match="robot_id must be a non-negative integer"):
        robot_velocity([0.0, 0.0], nb, F, robot_id=-1, neighbour_ids=[1, 2])
    with pytest.raises(ValueError, match="neighbour_ids must be integers"):
        robot_velocity([0.0, 0.0], nb, F, robot_id=0, neighbour_ids=[1.5, 2.0])


# --- the property: finite output of the documented shape, or ValueError ------------------------

GOOD = st.floats(-1e3, 1e3)
BAD_VALUES = st.sampled_from([math.nan, math.inf, -math.inf, 1.5e9, -1e300, 1e308])


@st.composite
def coordinates(draw: Any, rows: int | None = None) -> Any:
    """Mostly ``[n, 2]`` good positions; else wrong shapes, bad values, empty arrays."""
    kind = draw(st.sampled_from(["good", "good", "bad value", "bad shape", "empty", "list"]))
    n = rows if rows is not None else draw(st.integers(0, 5))
    if kind == "bad shape":
        shape = draw(hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4))
        return draw(hnp.arrays(np.float64, shape, elements=GOOD))
    if kind == "empty":
        return draw(st.sampled_from([[], np.zeros((0, 2)), np.zeros((0, 3)), np.zeros((0,))]))
    a = draw(hnp.arrays(np.float64, (n, 2), elements=GOOD))
    if kind == "bad value" and a.size:
        k = draw(st.integers(0, a.size - 1))
        a.reshape(-1)[k] = draw(BAD_VALUES)
    return a.tolist() if kind == "list" else a


def valid_points(x: Any, *, flat_empty: bool) -> bool:
    a = np.asarray(x)
    if flat_empty and a.shape == (0,):
        return True
    return bool(a.ndim == 2 and a.shape[1] == 2 and np.all(np.abs(a) <= LIMIT))


radii = st.one_of(
    st.floats(0.1, 100.0), st.just(math.inf), st.just(-1.0), st.just(0.0), st.just(math.nan),
    st.floats(-1e3, 1e3), st.just(True),
)


def valid_radius(r: Any) -> bool:
    return not isinstance(r, bool) and r > 0  # (NaN > 0 is False)


def switches(n: int) -> Any:
    return st.one_of(
        st.none(),
        hnp.arrays(np.bool_, n),
        hnp.arrays(np.bool_, st.integers(0, 6)),
        hnp.arrays(np.float64, n, elements=st.floats(0.0, 1.0)),
        hnp.arrays(np.int64, n, elements=st.integers(0, 2)),
    )


def valid_switch(a: Any, n: int) -> bool:
    if a is None:
        return True
    a = np.asarray(a)
    if a.shape != (n,):
        return False
    return a.dtype == bool or (a.dtype.kind == "i" and bool(np.all((a == 0) | (a == 1))))


def weights(n: int) -> Any:
    return st.one_of(
        st.booleans(), st.floats(-0.5, 1.5), st.just(math.nan),
        hnp.arrays(np.float64, st.integers(0, 6), elements=st.floats(0.0, 1.0)),
        hnp.arrays(np.float64, n, elements=st.one_of(st.floats(0.0, 1.0), st.just(math.nan))),
    )


def valid_weight(w: Any, n: int | None) -> bool:
    a = np.asarray(w, dtype=np.float64)
    if a.shape != () and (n is None or a.shape != (n,)):
        return False
    return bool(np.all((a >= 0.0) & (a <= 1.0)))


formations = st.sampled_from([F, sb.get_preset("paper-circle").formation, None, "ellipse"])
flows = st.sampled_from(["front", "back", "up", 1.0])

PROPERTY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check(call: Any, valid: bool, shape: tuple[int, ...] | None, dtype: Any = np.float64) -> None:
    """``call()`` returns a finite array of ``shape`` where ``valid``, else raises ValueError."""
    if not valid:
        with pytest.raises(ValueError):
            call()
        return
    out = call()
    assert isinstance(out, np.ndarray) and out.dtype == dtype
    if shape is not None:
        assert out.shape == shape
    if dtype == np.float64:
        assert np.all(np.isfinite(out))


@PROPERTY
@given(data=st.data(), n=st.integers(0, 5))
def test_swarm_velocity_returns_finite_vectors_or_raises_value_error(data: Any, n: int) -> None:
    p = data.draw(coordinates(rows=n))
    rows = np.asarray(p).shape[0] if valid_points(p, flat_empty=False) else n
    f = data.draw(formations)
    r = data.draw(radii)
    perp = data.draw(weights(rows))
    flow = data.draw(flows)
    active = data.draw(switches(rows))
    obstacles = data.draw(st.one_of(st.none(), coordinates()))
    valid = (
        valid_points(p, flat_empty=False) and isinstance(f, sb.Formation)
        and valid_radius(r) and valid_weight(perp, rows) and flow in ("front", "back")
        and valid_switch(active, rows)
        and (obstacles is None or valid_points(obstacles, flat_empty=True))
    )
    check(lambda: swarm_velocity(p, f, sensing_radius=r, perp=perp, flow=flow, active=active,
                                 obstacles=obstacles), valid, (rows, 2))


@PROPERTY
@given(data=st.data())
def test_robot_velocity_returns_a_finite_vector_or_raises_value_error(data: Any) -> None:
    p = data.draw(st.one_of(
        hnp.arrays(np.float64, 2, elements=st.one_of(GOOD, BAD_VALUES)),
        hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=3),
                   elements=GOOD),
    ))
    nb = data.draw(coordinates())
    f = data.draw(formations)
    r = data.draw(radii)
    perp = data.draw(st.one_of(st.booleans(), st.floats(-0.5, 1.5), st.just(math.nan)))
    flow = data.draw(flows)
    m = np.asarray(nb).shape[0] if np.asarray(nb).ndim == 2 else 0
    with_ids = data.draw(st.booleans())
    rid = data.draw(st.integers(-1, 5)) if with_ids else None
    nids = data.draw(hnp.arrays(np.int64, st.sampled_from([m, m + 1]),
                                elements=st.integers(-1, 6))) if with_ids else None
    valid = (
        np.shape(p) == (2,) and bool(np.all(np.abs(p) <= LIMIT))
        and valid_points(nb, flat_empty=True) and isinstance(f, sb.Formation)
        and valid_radius(r) and valid_weight(perp, None) and flow in ("front", "back")
        and (not with_ids or (rid >= 0 and nids.shape == (m,) and bool(np.all(nids >= 0))))
    )
    check(lambda: robot_velocity(p, nb, f, sensing_radius=r, perp=perp, flow=flow,
                                 robot_id=rid, neighbour_ids=nids), valid, (2,))


@PROPERTY
@given(data=st.data(), n=st.integers(0, 5))
def test_sense_and_within_return_masks_and_rows_or_raise_value_error(data: Any, n: int) -> None:
    p = data.draw(coordinates(rows=n))
    rows = np.asarray(p).shape[0] if valid_points(p, flat_empty=False) else n
    r = data.draw(radii)
    active = data.draw(switches(rows))
    valid = valid_points(p, flat_empty=False) and valid_radius(r) and valid_switch(active, rows)
    check(lambda: sense(p, r, active), valid, (rows, rows), dtype=np.bool_)
    me = data.draw(hnp.arrays(np.float64, st.sampled_from([(2,), (1, 2), (3,)]),
                              elements=st.one_of(GOOD, BAD_VALUES)))
    valid_w = (me.shape == (2,) and bool(np.all(np.abs(me) <= LIMIT))
               and valid_points(p, flat_empty=True) and valid_radius(r))
    check(lambda: within(me, p, r), valid_w, None)

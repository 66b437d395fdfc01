"""Tests of the simulator's parts: scheduled changes, stages, communication, failures and
joins, centre paths, heterogeneous fleets, the convoy, leader-follower, feedforward and the
large-swarm neighbour search.

Runs are short (dt 0.1 s where the claim is measured the same way) and cached per test
process: tests must not modify them. Each claim notes what was measured where it matters.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import swarmband
import swarmband.metrics as M
import swarmband.scenarios as S
import swarmband.sim as sim
import swarmband.sim.backends as backends_mod
from swarmband.dynamics import wrap_angle
from swarmband.fields import ellipse_perimeter, elliptic_distance, to_formation_frame
from swarmband.formations import Formation
from swarmband.sim import (
    CommsModel,
    Convoy,
    Engine,
    FormationPlan,
    Network,
    ParameterChange,
    Trajectory,
    enclosing_ellipse,
)

FAST = ("sim.dt=0.1", "sim.record_every=2")


def simulate(name: str, overrides: tuple[str, ...] = (), seed: int = 0) -> Trajectory:
    """A fresh run of a built-in scenario or a scenario file."""
    return swarmband.simulate(name, list(overrides), seed=seed).trajectory


@functools.cache
def run(name: str, overrides: tuple[str, ...] = (), seed: int = 0) -> Trajectory:
    """A cached run: shared by the tests of one process, never to be modified."""
    return simulate(name, overrides, seed)


def spec_of(name: str, overrides: tuple[str, ...] = (), seed: int = 0) -> sim.RunSpec:
    loaded = S.load(name, list(overrides))
    return S.build(loaded.scenario, loaded.source, loaded.base_dir, seed=seed)


def with_extra(tmp_path: Path, name: str, extra: str, file: str = "scenario.toml") -> str:
    """A scenario file: a built-in scenario's text with more TOML appended."""
    p = tmp_path / file
    p.write_text(S.builtin_text(name) + "\n" + extra, encoding="utf-8")
    return str(p)


def one_line_error(name: str, overrides: tuple[str, ...] = ()) -> S.ScenarioError:
    with pytest.raises(S.ScenarioError) as info:
        S.load(name, list(overrides))
    err = info.value
    assert "\n" not in str(err), str(err)
    return err


def set_event(time: float, values: str) -> str:
    return f'[[events]]\ntime = {time}\nkind = "set"\nvalues = {{ {values} }}\n'


def first_index_at_or_after(t: np.ndarray, time: float) -> int:
    return int(np.flatnonzero(t >= time - 1e-9)[0])


def log_times(tr: Trajectory, pattern: str) -> list[float]:
    """The times of the log lines that match a pattern."""
    out = []
    for line in tr.meta["log"]:
        if re.search(pattern, line):
            m = re.match(r"t = ([0-9.]+) s", line)
            assert m, line
            out.append(float(m.group(1)))
    return out


# -- scheduled parameter changes ('set' events) ------------------------------------------------

T_SET = 10.05  # between two steps (dt 0.1) and two records (every 0.2 s)


def _run_set(
    tmp_path: Path, name: str, values: str, duration: float, *more: str
) -> Trajectory:
    path = with_extra(tmp_path, name, set_event(T_SET, values))
    return simulate(path, (*FAST, f"sim.duration={duration}", *more))


def test_set_event_changes_R_star_exactly_at_its_time(tmp_path: Path) -> None:
    """paper-circle, R* 12 -> 20 at 10.05 s: the recorded R* switches at the first record
    >= 10.05 s (10.2 s) and never before; the robots end in the new band; the log says so.

    Measured (seeds 0-2, dt 0.1): time_to_band 15.4-20.6 s in the new band [18, 22], no
    collisions.
    """
    tr = _run_set(tmp_path, "paper-circle", "R_star = 20.0", 50.0)
    t, R = tr.t, tr.formation["R_star"]
    k = first_index_at_or_after(t, T_SET)
    assert t[k - 1] < T_SET < t[k]
    assert np.all(R[:k] == 12.0) and np.all(R[k:] == 20.0)
    r_in, r_out = tr.band()
    assert r_in[-1] == 18.0 and r_out[-1] == 22.0
    assert M.band_fraction_final(tr) == 1.0
    assert np.all(M.band_fraction(tr)[t >= 40.0] == 1.0)
    assert M.collisions(tr) == 0
    r = tr.elliptic_distance()[-1]
    assert np.all((r >= 18.0) & (r <= 22.0))
    # the log names the change, at the first simulation step at or after its time
    when = log_times(tr, r"R_star = 20\b")
    assert len(when) == 1, tr.meta["log"]
    assert T_SET - 1e-9 <= when[0] <= t[k] + 1e-9


def test_set_event_changes_shape_and_gamma(tmp_path: Path) -> None:
    """paper-ellipse read with gamma = B / A (24 m x 12 m) becomes a circle of R* = 24 m at
    10.05 s: gamma in the trajectory switches 0.5 -> 1 at the first record after, and the
    robots end on the circle (r measured with gamma = 1, which the old ellipse's band would not
    contain).

    Measured (seeds 0-2, dt 0.1): time_to_band 15.2-23.6 s, no collisions.
    """
    tr = _run_set(tmp_path, "paper-ellipse", 'shape = "circle", gamma = 1.0', 50.0,
                  "formation.reading.gamma=ratio", "formation.reading.avoid=distance")
    t, g = tr.t, tr.formation["gamma"]
    k = first_index_at_or_after(t, T_SET)
    assert np.all(g[:k] == 0.5) and np.all(g[k:] == 1.0)
    assert np.all(tr.formation["R_star"] == 24.0)
    assert M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0
    # on the circle: Euclidean distance from the centre in the band [22, 26]
    f = tr.formation
    d = np.hypot(tr.pos[-1, :, 0] - f["xc"][-1], tr.pos[-1, :, 1] - f["yc"][-1])
    assert np.all((d >= 22.0) & (d <= 26.0)), d
    # and not in the band of the old ellipse everywhere (the change had an effect)
    pf = to_formation_frame(tr.pos[-1], np.array([f["xc"][-1], f["yc"][-1]]), f["phi"][-1])
    r_old = elliptic_distance(pf, 0.5)
    assert np.any(r_old > 26.0)
    assert log_times(tr, r"gamma = 1\b"), tr.meta["log"]


def test_two_set_events_apply_in_time_order(tmp_path: Path) -> None:
    """Events given out of order are applied by time; the later one wins from its time."""
    extra = set_event(8.0, "R_star = 16.0") + set_event(4.0, "R_star = 14.0")
    tr = simulate(with_extra(tmp_path, "paper-circle", extra), (*FAST, "sim.duration=10"))
    t, R = tr.t, tr.formation["R_star"]
    assert np.all(R[t < 4.0 - 1e-9] == 12.0)
    assert np.all(R[(t >= 4.0 - 1e-9) & (t < 8.0 - 1e-9)] == 14.0)
    assert np.all(R[t >= 8.0 - 1e-9] == 16.0)


def test_set_event_with_an_unknown_key_is_one_line_error(tmp_path: Path) -> None:
    path = with_extra(tmp_path, "paper-circle", set_event(5.0, "R_star = 20.0, radius = 3.0"))
    err = one_line_error(path)
    msg = str(err)
    assert msg.startswith(path)
    assert err.key.startswith("events.0")
    assert "values" in msg and "'radius'" in msg
    assert "allowed" in msg and "R_star" in msg and "gamma" in msg


@pytest.mark.parametrize("values", ["values = {}", ""], ids=["empty", "missing"])
def test_set_event_without_values_is_one_line_error(tmp_path: Path, values: str) -> None:
    extra = f'[[events]]\ntime = 5.0\nkind = "set"\n{values}\n'
    path = with_extra(tmp_path, "paper-circle", extra)
    err = one_line_error(path)
    assert err.key.startswith("events.0")
    assert "values" in str(err)


def test_set_event_rejected_when_a_later_event_is_bad(tmp_path: Path) -> None:
    """The index in the key path is that of the bad event."""
    extra = set_event(3.0, "R_star = 14.0") + set_event(5.0, "Rstar = 20.0")
    err = one_line_error(with_extra(tmp_path, "paper-circle", extra))
    assert err.key.startswith("events.1")
    assert "'Rstar'" in str(err)


@pytest.mark.parametrize(
    "values",
    ["R_star = -5.0", 'shape = "blob"', "dR_in = 30.0"],
    ids=["negative", "shape", "dR_in"],
)
def test_set_event_with_a_bad_value_is_rejected_at_load(tmp_path: Path, values: str) -> None:
    path = with_extra(tmp_path, "paper-circle", set_event(5.0, values))
    err = one_line_error(path)
    assert err.key.startswith("events.0")


# -- stages by member count ---------------------------------------------------------------------

BASE = Formation(shape="ellipse", R_star=12.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4)


def test_stage_overrides_below_at_and_above_a_stage() -> None:
    plan = FormationPlan(base=BASE, stages={10: {"R_star": 24.0}, 15: {"R_star": 30.0}})
    assert plan.overrides(0.0, 9) == {}
    assert plan.overrides(0.0, 10) == {"R_star": 24.0}
    assert plan.overrides(0.0, 12) == {"R_star": 24.0}
    assert plan.overrides(0.0, 15) == {"R_star": 30.0}
    assert plan.overrides(0.0, 100) == {"R_star": 30.0}
    for n, R in ((1, 12.0), (9, 12.0), (10, 24.0), (14, 24.0), (15, 30.0), (40, 30.0)):
        f = plan.formation(0.0, n, (3.0, -4.0), 0.7)
        assert f.R_star == R, n
        assert f.center == (3.0, -4.0) and f.heading == 0.7
        assert f.gamma == 0.5 and f.dR_avoid == 4.4  # untouched parameters stay


def test_stage_wins_over_a_scheduled_change_and_changes_apply_by_time() -> None:
    plan = FormationPlan(
        base=BASE,
        stages={10: {"R_star": 24.0}},
        changes=(ParameterChange(20.0, {"gamma": 0.8}), ParameterChange(5.0, {"R_star": 16.0})),
    )
    assert [c.time for c in plan.changes] == [5.0, 20.0]
    assert plan.overrides(4.9, 5) == {}
    assert plan.overrides(5.0, 5) == {"R_star": 16.0}
    assert plan.overrides(25.0, 5) == {"R_star": 16.0, "gamma": 0.8}
    assert plan.overrides(25.0, 10) == {"R_star": 24.0, "gamma": 0.8}


def test_the_plan_hands_out_each_formation_and_its_constants_once() -> None:
    """:meth:`FormationPlan.at`: the formation at the origin and its field constants, the
    same objects while neither the changes applied, the members known nor the shape change."""
    plan = FormationPlan(
        base=BASE, stages={10: {"R_star": 24.0}}, changes=(ParameterChange(5.0, {"gamma": 0.8}),)
    )
    f, fp = plan.at(0.0, 5)
    assert f == plan.formation(0.0, 5, (0.0, 0.0), 0.0)
    assert fp == f.field_params()
    assert plan.at(4.0, 5)[0] is f and plan.at(4.0, 5)[1] is fp
    assert plan.at(6.0, 5)[0].gamma == 0.8  # the scheduled change applied
    assert plan.at(0.0, 10)[0].R_star == 24.0  # the stage of 10 members
    wide, _ = plan.at(0.0, 5, {"R_star": 30.0})  # the convoy's ellipse
    assert wide.R_star == 30.0 and plan.at(0.0, 5)[0] is f


@pytest.mark.parametrize("n_known", [1, 5, 9, 10, 13])
def test_dR_avoid_fill_is_fill_times_perimeter_over_n(n_known: int) -> None:
    fill = 0.9
    plan = FormationPlan(base=BASE, stages={10: {"R_star": 24.0}}, dR_avoid_fill=fill)
    f = plan.formation(0.0, n_known, (0.0, 0.0), 0.0)
    R = 24.0 if n_known >= 10 else 12.0
    # Ramanujan's perimeter with a = R*, b = gamma R*, written out here
    a, b = R, 0.5 * R
    p = math.pi * math.sqrt(2.0 * (a * a + b * b) - (a - b) ** 2 / 2.0)
    assert f.dR_avoid == pytest.approx(fill * p / n_known, rel=1e-12)
    assert f.dR_avoid == pytest.approx(fill * ellipse_perimeter(a, b) / n_known, rel=1e-12)


def test_dR_avoid_fill_out_of_range_is_rejected() -> None:
    for bad in (0.0, -0.1, 1.6):
        with pytest.raises(ValueError, match="dR_avoid_fill"):
            FormationPlan(base=BASE, dR_avoid_fill=bad)


# -- communication model ------------------------------------------------------------------------

DT = 0.1


def drive_network(
    model: CommsModel,
    n: int,
    duration: float,
    broadcasting: Callable[[float], np.ndarray] | None = None,
    seed: int = 0,
) -> tuple[Network, list[tuple[float, Any, np.ndarray]]]:
    """Step a Network at DT; each robot's fix is (t, robot index): it tells when it was sent
    and by whom.

    Returns the network and, per step, ``(t, heard positions [n, n, 2], members_known [n])``;
    the heard positions are None with perfect links (no per-receiver tables).
    """
    net = Network(model, n, np.random.default_rng(seed))
    steps: list[tuple[float, Any, np.ndarray]] = []
    everyone = np.ones(n, dtype=bool)
    for k in range(round(duration / DT) + 1):
        t = k * DT
        b = everyone if broadcasting is None else broadcasting(t)
        fixes = np.stack([np.full(n, t), np.arange(n, dtype=float)], axis=-1)
        net.exchange(t, fixes, b)
        heard = net.heard_pos.copy() if not model.perfect_links else None
        steps.append((t, heard, net.members_known(t, everyone)))
    return net, steps


def test_latency_delivers_a_broadcast_only_after_latency_seconds() -> None:
    latency = 0.3
    net, steps = drive_network(CommsModel(latency=latency), 3, 2.0)
    np.testing.assert_allclose(net.heard_t[~np.eye(3, dtype=bool)], 2.0 - latency, atol=1e-9)
    for t, heard, known in steps:
        off = ~np.eye(3, dtype=bool)
        sent = heard[..., 0][off]  # when what each robot holds was sent
        if t < latency - 1e-9:
            assert np.all(known == 1)  # nothing has arrived yet: each knows only itself
        else:
            # what is held is exactly latency old: sent at t - latency
            np.testing.assert_allclose(sent, t - latency, atol=1e-9)
            assert np.all(known == 3)
    # the sender's identity travels with the broadcast
    np.testing.assert_array_equal(steps[-1][1][0, 1:, 1], [1.0, 2.0])


def test_period_broadcasts_only_every_period() -> None:
    period = 0.5
    _, steps = drive_network(CommsModel(period=period), 3, 5.0)
    sent = np.array([heard[0, 1, 0] for _, heard, _ in steps])
    times = np.unique(sent)
    np.testing.assert_allclose(times, np.arange(0.0, 5.0 + 1e-9, period), atol=1e-9)
    for t, s in zip((st[0] for st in steps), sent, strict=True):
        assert t - period - 1e-9 < s <= t + 1e-9  # the freshest is under a period old


def test_period_not_a_multiple_of_dt_never_broadcasts_more_often() -> None:
    period = 0.25
    _, steps = drive_network(CommsModel(period=period), 2, 10.0)
    times = np.unique([heard[0, 1, 0] for _, heard, _ in steps])
    gaps = np.diff(times)
    assert np.all(gaps >= period - 1e-9) and np.all(gaps < period + DT + 1e-9)


@pytest.mark.parametrize("loss", [0.1, 0.3, 0.6])
def test_loss_fraction_of_receptions_is_one_minus_p(loss: float) -> None:
    n, duration = 6, 200.0
    net = Network(CommsModel(loss=loss), n, np.random.default_rng(1))
    received = offered = 0
    off = ~np.eye(n, dtype=bool)
    for k in range(round(duration / DT) + 1):
        t = k * DT
        net.exchange(t, np.zeros((n, 2)), np.ones(n, dtype=bool))
        received += int(np.count_nonzero(np.abs(net.heard_t[off] - t) < 1e-9))
        offered += int(off.sum())
    frac = received / offered
    sd = math.sqrt(loss * (1 - loss) / offered)  # 60 000 receptions offered
    assert abs(frac - (1 - loss)) < 5 * sd + 1e-3, (frac, 1 - loss)


def test_loss_is_drawn_from_the_seeded_generator() -> None:
    def heard_times(seed: int) -> np.ndarray:
        net, _ = drive_network(CommsModel(loss=0.5), 4, 3.0, seed=seed)
        return net.heard_t.copy()

    np.testing.assert_array_equal(heard_times(3), heard_times(3))
    assert not np.array_equal(heard_times(3), heard_times(4))


def test_gps_sigma_is_the_standard_deviation_of_the_fixes() -> None:
    sigma = 0.7
    net = Network(CommsModel(gps_sigma=sigma), 5000, np.random.default_rng(2))
    true = np.random.default_rng(9).uniform(-100, 100, (5000, 2))
    err = np.concatenate([net.gps(true) - true for _ in range(4)])
    assert abs(err.mean()) < 0.02
    np.testing.assert_allclose(err.std(axis=0), sigma, rtol=0.02)
    assert np.corrcoef(err[:, 0], err[:, 1])[0, 1] == pytest.approx(0.0, abs=0.02)
    exact = Network(CommsModel(), 3, np.random.default_rng(0))
    np.testing.assert_array_equal(exact.gps(true[:3]), true[:3])


@pytest.mark.parametrize(
    "model",
    [CommsModel(timeout=3.0), CommsModel(period=0.1, timeout=3.0), CommsModel(latency=0.1)],
    ids=["perfect", "tables", "latency"],
)
def test_timeout_drops_a_silent_member_exactly_after_timeout(model: CommsModel) -> None:
    """Robot 2 broadcasts last at t = 1.0 s; it is known while t - 1.0 <= timeout (the time
    of sending counts, latency or not) and forgotten at the next step."""
    n, silent_from = 4, 1.05

    def broadcasting(t: float) -> np.ndarray:
        b = np.ones(n, dtype=bool)
        b[2] = t < silent_from
        return b

    _, steps = drive_network(model, n, 6.0, broadcasting)
    for t, _, known in steps:
        if t < model.latency - 1e-9:
            continue
        others = np.delete(known, 2)
        if t - 1.0 <= model.timeout + 1e-9:
            assert np.all(others == n), (t, known)
        else:
            assert np.all(others == n - 1), (t, known)
    t_drop = next(t for t, _, k in steps if k[0] == n - 1)
    assert t_drop == pytest.approx(1.0 + model.timeout + DT, abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"period": -0.1}, "period"),
        ({"latency": -1.0}, "latency"),
        ({"latency": math.inf}, "latency"),
        ({"gps_sigma": -0.5}, "gps_sigma"),
        ({"gps_sigma": math.nan}, "gps_sigma"),
        ({"loss": 1.0}, "loss"),
        ({"loss": -0.1}, "loss"),
        ({"timeout": 0.0}, "timeout"),
        ({"timeout": math.inf}, "timeout"),
    ],
)
def test_invalid_comms_parameters_raise_naming_them(kwargs: dict[str, float], name: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name} = "):
        CommsModel(**kwargs)


# -- robots act on the last states they received -------------------------------------------

TWO = (
    "swarm.n_robots=2",
    "init.positions=[[12.0, 0.0], [14.0, 3.0]]",
    "sim.duration=10",
    "sim.dt=0.1",
    "sim.record_every=1",
    "formation.perp_until=100.0",
)


def test_robots_steer_by_the_last_broadcast_they_heard(tmp_path: Path) -> None:
    """With one broadcast in the whole run (period 100 s), robot 0 avoids robot 1 where it
    was at t = 0: its path is the same as when robot 1 stops right after broadcasting, and
    differs from the path with perfect links, where it sees robot 1 move.

    Measured: robot 1 moves 6.7 m; robot 0's path differs by up to 3.5 m from the one with
    perfect links and by 4.5 m from the one it takes alone.
    """
    stale = (*TWO, "comms.period=100", "comms.timeout=100")
    spec = spec_of("tuned-circle", stale)
    eng = Engine(spec)
    a = eng.run()
    # robot 1 moved well away from where robot 0 believes it is
    assert np.hypot(*(a.pos[-1, 1] - a.pos[0, 1])) > 5.0
    np.testing.assert_array_equal(eng.net.heard_pos[0, 1], a.pos[0, 1])
    np.testing.assert_array_equal(eng.net.heard_t[0, 1], 0.0)
    # robot 1 frozen after its broadcast at t = 0 (it fails at 0.05 s): robot 0 does the same
    frozen = simulate(
        with_extra(
            tmp_path, "tuned-circle", '[[events]]\ntime = 0.05\nkind = "fail"\nrobots = [1]\n'
        ),
        stale,
    )
    assert np.all(frozen.pos[2:, 1] == frozen.pos[1, 1])
    np.testing.assert_array_equal(a.pos[:, 0], frozen.pos[:, 0])
    # the stale robot 1 does push robot 0 (alone it would go elsewhere) ...
    alone = simulate("tuned-circle", (*TWO, "swarm.n_robots=1", "init.positions=[[12.0, 0.0]]"))
    assert np.abs(alone.pos[:, 0] - a.pos[:, 0]).max() > 1.0
    # ... and with perfect links robot 0 sees robot 1 move, and goes elsewhere too
    live = run("tuned-circle", TWO)
    assert np.abs(live.pos[:, 0] - a.pos[:, 0]).max() > 1.0


# -- failures and joins ------------------------------------------------------------------------

EVENTS = (
    '[[events]]\ntime = 8.0\nkind = "join"\nrobots = [4]\n'
    '[[events]]\ntime = 15.0\nkind = "fail"\nrobots = [5]\n'
)
SIX = ("swarm.n_robots=6", "sim.dt=0.1", "sim.record_every=1", "sim.duration=25")


def test_failed_robot_stops_and_joiner_is_inactive_before_it_joins(tmp_path: Path) -> None:
    tr = simulate(with_extra(tmp_path, "paper-circle", EVENTS), SIX)
    t = tr.t
    before, after = t < 15.0 - 1e-9, t >= 15.0 - 1e-9
    # the failed robot: active until 15 s, then stopped where it was, speed 0, inactive
    assert np.all(tr.active[before, 5]) and not np.any(tr.active[after, 5])
    k = first_index_at_or_after(t, 15.0)
    assert np.all(tr.pos[after, 5] == tr.pos[k, 5])
    assert np.all(tr.speed[t > 15.0 + 1e-9, 5] == 0.0)
    assert np.all(tr.heading[after, 5] == tr.heading[k, 5])
    assert np.hypot(*(tr.pos[k, 5] - tr.pos[0, 5])) > 1.0  # it had been moving
    assert np.any(tr.speed[before, 5] > 0.1)
    # the joiner: inactive and still at its start before 8 s, active from 8 s, then moves
    early = t < 8.0 - 1e-9
    assert not np.any(tr.active[early, 4]) and np.all(tr.active[~early, 4])
    assert np.all(tr.pos[early, 4] == tr.pos[0, 4]) and np.all(tr.speed[early, 4] == 0.0)
    assert np.hypot(*(tr.pos[-1, 4] - tr.pos[0, 4])) > 1.0
    # the others are active throughout
    assert np.all(tr.active[:, :4])
    assert tr.active.sum(axis=1).tolist() == [
        5 if ti < 8.0 - 1e-9 else 6 if ti < 15.0 - 1e-9 else 5 for ti in t
    ]
    assert log_times(tr, r"robots \[4\] joined") == [8.0]
    assert log_times(tr, r"robots \[5\] failed") == [15.0]


def test_failed_robot_has_speed_zero_from_its_fail_time(tmp_path: Path) -> None:
    tr = simulate(with_extra(tmp_path, "paper-circle", EVENTS), SIX)
    inactive = ~tr.active[:, 5]
    assert inactive.any()
    np.testing.assert_array_equal(tr.speed[inactive, 5], 0.0)


@pytest.mark.parametrize(
    ("comms", "last_broadcast"),
    [((), 14.9), (("comms.period=0.5",), 14.5)],
    ids=["perfect", "period0.5"],
)
def test_failed_member_forgotten_only_after_the_timeout(
    tmp_path: Path, comms: tuple[str, ...], last_broadcast: float
) -> None:
    """dR_avoid re-chosen as 0.9 perimeter / members known: the formation's dR_avoid shows
    how many members the survivors believe in. A joiner counts from its first broadcast; a
    failed robot still counts until timeout seconds after its last broadcast."""
    overrides = (*SIX, "formation.dR_avoid_fill=0.9", "comms.timeout=3.0", *comms)
    tr = simulate(with_extra(tmp_path, "paper-circle", EVENTS), overrides)
    t, dR = tr.t, tr.formation["dR_avoid"]
    p = ellipse_perimeter(12.0, 12.0)
    with5, with6 = 0.9 * p / 5, 0.9 * p / 6
    first_heard_joiner = 8.0  # a broadcast is due at 8.0 s in both cases
    forgotten = last_broadcast + 3.0  # still known at this time, forgotten at the next step
    known6 = (t >= first_heard_joiner - 1e-9) & (t <= forgotten + 1e-9)
    np.testing.assert_allclose(dR[known6], with6, rtol=1e-12)
    np.testing.assert_allclose(dR[~known6], with5, rtol=1e-12)
    assert t[~known6 & (t > 15.0)][0] == pytest.approx(forgotten + 0.1, abs=1e-9)


FAIL_AT_20 = '[[events]]\ntime = 20.0\nkind = "fail"\nrobots = [3]\n'
FIVE = ("swarm.n_robots=5", "sim.dt=0.1", "sim.record_every=1", "sim.duration=30")


def test_failed_robot_is_avoided_until_the_timeout_then_not(tmp_path: Path) -> None:
    """Broadcasts every step (period = dt): robot 3 fails at 20 s, last heard at 19.9 s.
    With timeout 3 s the others avoid it (where it stopped) up to 22.9 s, and then no more:
    positions equal those of a run with timeout 100 s up to 23.0 s, and differ after."""
    path = with_extra(tmp_path, "paper-circle", FAIL_AT_20)
    short = simulate(path, (*FIVE, "comms.period=0.1", "comms.timeout=3"))
    long = simulate(path, (*FIVE, "comms.period=0.1", "comms.timeout=100"))
    t = short.t
    same = t <= 23.0 + 1e-9
    np.testing.assert_array_equal(short.pos[same], long.pos[same])
    k = first_index_at_or_after(t, 23.1)
    assert not np.array_equal(short.pos[k], long.pos[k])


def test_perfect_links_avoid_a_failed_robot_until_the_timeout_too(tmp_path: Path) -> None:
    path = with_extra(tmp_path, "paper-circle", FAIL_AT_20)
    perfect = simulate(path, (*FIVE, "comms.timeout=3"))
    tables = simulate(path, (*FIVE, "comms.period=0.1", "comms.timeout=3"))
    t = perfect.t
    np.testing.assert_array_equal(perfect.pos[t <= 20.0], tables.pos[t <= 20.0])
    np.testing.assert_allclose(perfect.pos, tables.pos, atol=1e-9)


# -- centre paths -------------------------------------------------------------------------------


def test_fixed_centre_never_moves() -> None:
    c = sim.fixed((3.0, -2.0), heading=0.4)
    for t in (0.0, 1.0, 1e4):
        np.testing.assert_array_equal(c.position(t), [3.0, -2.0])
        assert c.heading(t) == 0.4
    assert c.duration == 0.0


def test_waypoints_at_a_speed_with_a_start_time_hold() -> None:
    """[0,0] -> [30,0] -> [30,40] at 2 m/s after a 5 s hold: arrival at 5 + 70 / 2 = 40 s."""
    c = sim.waypoints([[0.0, 0.0], [30.0, 0.0], [30.0, 40.0]], speed=2.0, start_time=5.0)
    assert c.t[-1] == pytest.approx(5.0 + 70.0 / 2.0)
    expect = {
        0.0: (0.0, 0.0),
        5.0: (0.0, 0.0),
        10.0: (10.0, 0.0),
        20.0: (30.0, 0.0),
        30.0: (30.0, 20.0),
        40.0: (30.0, 40.0),
        100.0: (30.0, 40.0),
    }
    for t, xy in expect.items():
        np.testing.assert_allclose(c.position(t), xy, atol=1e-12, err_msg=str(t))
    # heading: the first segment's direction while holding, each segment's direction along
    # it (away from the corner by more than half the heading window), the last one at rest
    assert c.heading(1.0) == pytest.approx(0.0)
    assert c.heading(10.0) == pytest.approx(0.0)
    assert c.heading(30.0) == pytest.approx(math.pi / 2)
    assert c.heading(200.0) == pytest.approx(math.pi / 2)
    # the speed along the path
    assert np.hypot(*c.velocity(12.0)) == pytest.approx(2.0)
    assert np.hypot(*c.velocity(2.0)) == pytest.approx(0.0)
    assert np.hypot(*c.velocity(60.0)) == pytest.approx(0.0)


def test_waypoints_heading_is_atan2_of_the_segment_or_fixed() -> None:
    c = sim.waypoints([[1.0, 1.0], [-29.0, -39.0]], speed=5.0)  # 50 m in 10 s
    assert c.t[0] == 0.0 and c.t[-1] == pytest.approx(10.0)
    np.testing.assert_allclose(c.position(5.0), [-14.0, -19.0])
    for t in (0.0, 5.0, 10.0, 50.0):
        assert c.heading(t) == pytest.approx(math.atan2(-40.0, -30.0))
    fixed_heading = sim.waypoints([[1.0, 1.0], [-29.0, -39.0]], speed=5.0, heading=0.25)
    assert all(fixed_heading.heading(t) == 0.25 for t in (0.0, 5.0, 50.0))
    # repeated points are dropped; one point only is a fixed centre
    rep = sim.waypoints([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0]], speed=1.0)
    assert rep.t.tolist() == [0.0, 10.0]
    single = sim.waypoints([[4.0, 5.0]], speed=1.0)
    np.testing.assert_array_equal(single.position(30.0), [4.0, 5.0])
    with pytest.raises(ValueError, match="speed"):
        sim.waypoints([[0.0, 0.0], [1.0, 0.0]], speed=0.0)


def test_track_interpolates_linearly_and_holds_at_the_ends() -> None:
    c = sim.track([10.0, 20.0, 40.0, 60.0], [[0.0, 0.0], [20.0, 0.0], [20.0, 0.0], [20.0, 30.0]])
    np.testing.assert_array_equal(c.t, [0.0, 10.0, 30.0, 50.0])  # shifted to start at 0
    expect = {-5.0: (0.0, 0.0), 0.0: (0.0, 0.0), 2.5: (5.0, 0.0), 20.0: (20.0, 0.0)}
    expect.update({40.0: (20.0, 15.0), 50.0: (20.0, 30.0), 99.0: (20.0, 30.0)})
    for t, xy in expect.items():
        np.testing.assert_allclose(c.position(t), xy, atol=1e-12, err_msg=str(t))
    assert c.heading(5.0) == pytest.approx(0.0)
    assert c.heading(20.0) == pytest.approx(0.0)  # stationary: keeps the heading of travel
    assert c.heading(40.0) == pytest.approx(math.pi / 2)
    assert c.heading(80.0) == pytest.approx(math.pi / 2)
    assert sim.track([0.0, 1.0], [[0.0, 0.0], [1.0, 1.0]], heading=-1.0).heading(0.5) == -1.0
    with pytest.raises(ValueError, match="strictly increasing"):
        sim.track([0.0, 1.0, 1.0], [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])


TRACKED = """
name = "tracked"

[swarm]
n_robots = 8
max_speed = 2.0
sensing_radius = 30.0

[formation]
shape = "ellipse"
R_star = 16.0
gamma = 0.5
dR_in = 2.0
dR_out = 2.0
dR_avoid = 8.0
perp_until = 20.0

[center]
path = "track"
track = [[0.0, 0.0, 0.0], [20.0, 20.0, 0.0], [40.0, 20.0, 20.0]]

[init]
spread = 20.0

[sim]
duration = 50.0
dt = 0.1
"""


def test_scenario_track_path_end_to_end(tmp_path: Path) -> None:
    """An ellipse around a centre on a time-stamped track (1 m/s, a left turn at 20 s): the
    recorded centre is the track's interpolation, the heading its direction of travel, and
    the robots come along.

    Measured (seed 0, dt 0.1): band fraction 1 at the end, no collisions.
    """
    path = tmp_path / "tracked.toml"
    path.write_text(TRACKED, encoding="utf-8")
    tr = simulate(str(path))
    f, t = tr.formation, tr.t
    xy = np.stack([np.interp(t, [0, 20, 40], [0, 20, 20]), np.interp(t, [0, 20, 40], [0, 0, 20])])
    np.testing.assert_allclose(f["xc"], xy[0], atol=1e-9)
    np.testing.assert_allclose(f["yc"], xy[1], atol=1e-9)
    np.testing.assert_allclose(f["phi"][(t > 3.0) & (t < 17.0)], 0.0, atol=1e-12)
    np.testing.assert_allclose(f["phi"][t > 23.0], math.pi / 2, atol=1e-12)
    assert M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0
    # the ellipse turned with the centre: its long axis is now along y
    pf = tr.formation_frame()[-1]
    assert np.ptp(pf[:, 0]) > 1.5 * np.ptp(pf[:, 1])
    world = tr.pos[-1] - [20.0, 20.0]
    assert np.ptp(world[:, 1]) > 1.5 * np.ptp(world[:, 0])


@pytest.mark.parametrize(
    "points",
    [
        "[[0.0, 0.0, 0.0], [0.0, 5.0, 0.0]]",
        "[[0.0, 0.0, 0.0], [10.0, 5.0, 0.0], [5.0, 5.0, 5.0]]",
        "[[0.0, 0.0, 0.0]]",
    ],
    ids=["equal", "decreasing", "one-point"],
)
def test_scenario_track_rejects_bad_times_in_one_line(points: str) -> None:
    err = one_line_error("paper-circle", ('center.path="track"', f"center.track={points}"))
    assert err.key.startswith("center")
    assert "track" in str(err)


# -- heterogeneous fleets -----------------------------------------------------------------------

GROUPS = """
[[swarm.groups]]
count = 3
vehicle = "holonomic"
max_speed = 2.0

[[swarm.groups]]
count = 3
vehicle = "ackermann"
max_speed = 1.5
params = { wheelbase = 0.33, max_steer = 0.5, max_accel = 2.0 }
"""
MIXED = ("swarm.n_robots=6", "sim.dt=0.1", "sim.record_every=1", "sim.duration=40")


def test_mixed_fleet_respects_each_groups_limits(tmp_path: Path) -> None:
    """3 holonomic robots (2 m/s) and 3 Ackermann UGVs (1.5 m/s, turning radius
    0.33 / tan 0.5 = 0.60 m) on paper-circle: each keeps its own limits.

    Measured (seed 0, dt 0.1): top speeds 2.0 and 1.5 m/s reached, the steering lock used
    (curvature 1.0 / r_min at most); time_to_band 18.8 s, band fraction 1 at 40 s.
    """
    tr = simulate(with_extra(tmp_path, "paper-circle", GROUPS), MIXED)
    holo, acker = slice(0, 3), slice(3, 6)
    assert tr.speed[:, holo].max() <= 2.0 + 1e-12
    assert tr.speed[:, acker].max() <= 1.5 + 1e-12
    assert tr.speed[:, holo].max() > 1.9 and tr.speed[:, acker].max() > 1.4  # both used
    # the distance moved per step obeys the same limits
    step = np.hypot(*np.diff(tr.pos, axis=0).transpose(2, 0, 1))
    assert step[:, holo].max() <= 2.0 * 0.1 * (1 + 1e-9)
    assert step[:, acker].max() <= 1.5 * 0.1 * (1 + 1e-9)
    # Ackermann: heading change per step <= path length / minimum turning radius
    r_min = 0.33 / math.tan(0.5)
    turn = np.abs(wrap_angle(np.diff(tr.heading[:, acker], axis=0)))
    assert np.all(turn <= step[:, acker] / r_min * (1 + 1e-9) + 1e-12)
    moving = step[:, acker] > 1e-3
    assert (turn[moving] / step[:, acker][moving]).max() * r_min > 0.9  # the lock is used
    # holonomic robots turn on the spot: their heading is free (and does jump)
    assert np.any(np.abs(wrap_angle(np.diff(tr.heading[:, holo], axis=0))) > 0.5)
    assert M.band_fraction_final(tr) == 1.0
    assert M.collisions(tr) == 0


def test_groups_must_add_up_to_n_robots(tmp_path: Path) -> None:
    err = one_line_error(with_extra(tmp_path, "paper-circle", GROUPS), ("swarm.n_robots=7",))
    assert err.key.startswith("swarm")
    assert "groups" in str(err) and "6" in str(err) and "7" in str(err)


# -- convoy -------------------------------------------------------------------------------------

ROAD = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 200.0]])


def _convoy(**kw: float) -> Convoy:
    args = {"n_vehicles": 3, "speed": 2.0, "turn_speed": 0.5, "time_gap": 5.0, "turn_zone": 20.0}
    args.update(kw)
    return Convoy(road=ROAD, **args)  # type: ignore[arg-type]


def test_convoy_vehicles_keep_the_time_gap_along_the_road() -> None:
    cv = _convoy()
    t = np.arange(0.0, 250.0, 0.5)
    pos, hdg = cv.positions(t)
    assert pos.shape == (t.size, 3, 2) and hdg.shape == (t.size, 3)
    lead, _ = cv.positions(t - 5.0)
    for j in range(3):  # vehicle j is where the lead was j time gaps ago
        pj, hj = cv.positions(t - 5.0 * j)
        np.testing.assert_allclose(pos[:, j], pj[:, 0], atol=1e-9)
        np.testing.assert_allclose(hdg[:, j], hj[:, 0], atol=1e-12)
    np.testing.assert_allclose(pos[:, 1], lead[:, 0], atol=1e-9)
    # on the first straight (all three well before the turn zone): speed x gap apart
    s = np.stack([cv.lead_arc_length(t - 5.0 * j) for j in range(3)], axis=-1)
    straight = s[:, 0] < 180.0 - 1.0
    gaps = -np.diff(s, axis=1)
    np.testing.assert_allclose(gaps[straight], 2.0 * 5.0, atol=1e-9)
    d = np.hypot(*np.diff(pos, axis=1).transpose(2, 0, 1))
    np.testing.assert_allclose(d[straight], 10.0, atol=1e-9)
    assert np.all(hdg[straight] == 0.0)
    assert np.allclose(hdg[s[:, 2] > 220.0], math.pi / 2)  # all through the turn: heading north


def test_convoy_slows_to_turn_speed_near_a_corner_and_bunches_up() -> None:
    cv = _convoy()
    t = np.arange(0.0, 250.0, 0.05)
    s = cv.lead_arc_length(t)
    v = np.diff(s) / 0.05
    mid = s[:-1]
    assert np.allclose(v[mid < 179.0], 2.0, atol=1e-9)
    assert np.allclose(v[(mid > 181.0) & (mid < 219.0)], 0.5, atol=1e-9)
    assert np.allclose(v[mid > 221.0], 2.0, atol=1e-9)
    # the arc-length gap shrinks from speed x gap = 10 m to turn_speed x gap = 2.5 m
    s3 = np.stack([cv.lead_arc_length(t - 5.0 * j) for j in range(3)], axis=-1)
    gaps = -np.diff(s3, axis=1)
    both_in = (np.abs(s3[:, :2] - 200.0) < 19.0).all(axis=1)
    assert both_in.any()
    np.testing.assert_allclose(gaps[both_in, 0], 2.5, atol=0.15)  # the 0.05 s integration
    assert gaps.min() == pytest.approx(2.5, abs=0.15)
    assert gaps.max() == pytest.approx(10.0, abs=1e-6)
    # a bend under 20 degrees is not a turn: no slowing down
    gentle = Convoy(road=np.array([[0.0, 0.0], [100.0, 0.0], [200.0, 30.0]]), speed=2.0)
    sg = gentle.lead_arc_length(np.arange(0.0, 100.0, 0.5))
    assert np.allclose(np.diff(sg) / 0.5, 2.0)


def test_enclosing_ellipse_of_a_straight_convoy() -> None:
    """Vehicles in a line along the heading: A = half their length + margin, B = margin, the
    centre at their midpoint; the end vehicles lie at elliptic distance R* - margin."""
    theta, margin = 0.6, 12.0
    u = np.array([math.cos(theta), math.sin(theta)])
    veh = np.array([5.0, -3.0]) + np.array([[40.0], [28.0], [10.0], [-8.0]]) * u
    c, hdg, A, B = enclosing_ellipse(veh, theta, margin)
    assert hdg == theta
    np.testing.assert_allclose(c, np.array([5.0, -3.0]) + 16.0 * u, atol=1e-12)
    assert A == pytest.approx(24.0 + margin) and B == pytest.approx(margin)
    r = elliptic_distance(to_formation_frame(veh, c, hdg), B / A)
    assert np.all(r <= A - margin + 1e-9)
    assert r.max() == pytest.approx(A - margin)


def test_enclosing_ellipse_orientation_is_the_heading_given_and_spans_the_extent() -> None:
    rng = np.random.default_rng(5)
    for _ in range(20):
        veh = rng.uniform(-30.0, 30.0, (4, 2))
        theta = float(rng.uniform(-math.pi, math.pi))
        c, hdg, A, B = enclosing_ellipse(veh, theta, 7.0)
        assert hdg == theta
        pf = to_formation_frame(veh, c, hdg)
        # the centre is the middle of the extent along and across the heading
        assert pf[:, 0].max() == pytest.approx(-pf[:, 0].min())
        assert pf[:, 1].max() == pytest.approx(-pf[:, 1].min())
        # the smallest ellipse of the extent's aspect containing every vehicle, plus the margin
        a0, b0 = pf[:, 0].max(), pf[:, 1].max()
        scale = max(1.0, float(np.sqrt(((pf[:, 0] / a0) ** 2 + (pf[:, 1] / b0) ** 2).max())))
        assert A == pytest.approx(scale * a0 + 7.0)
        assert B == pytest.approx(scale * b0 + 7.0)
        assert np.all((pf[:, 0] / (A - 7.0)) ** 2 + (pf[:, 1] / (B - 7.0)) ** 2 <= 1 + 1e-9)


def test_paper_convoy_ellipse_contains_its_vehicles_all_along_the_road() -> None:
    """The engine's choice of axis (tail to lead) and enclosing_ellipse over the whole
    paper-convoy drive: every vehicle inside, at elliptic distance <= R* - margin + 0.5 m.

    Measured: r - (R* - margin) <= 0.40 m (in the turn, the convoy L-shaped).
    """
    spec = spec_of("paper-convoy")
    cv, margin = spec.convoy, spec.convoy_margin
    assert cv is not None
    t = np.arange(0.0, spec.duration, 1.0)
    pos, hdg = cv.positions(t)
    worst = -math.inf
    for k in range(t.size):
        tail_to_lead = pos[k, 0] - pos[k, -1]
        h = (
            math.atan2(tail_to_lead[1], tail_to_lead[0])
            if np.hypot(*tail_to_lead) > 1
            else hdg[k, 0]
        )
        c, h, A, B = enclosing_ellipse(pos[k], h, margin)
        r = elliptic_distance(to_formation_frame(pos[k], c, h), B / A)
        assert np.all(r < A)
        worst = max(worst, float((r - (A - margin)).max()))
    assert worst <= 0.5


def test_enclosing_ellipse_contains_an_l_shaped_convoy_with_the_margin() -> None:
    veh = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    margin = 1.0
    c, h, A, B = enclosing_ellipse(veh, 0.0, margin)
    r = elliptic_distance(to_formation_frame(veh, c, h), B / A)
    assert np.all(r <= A - margin + 1e-9), (r, A)


# -- leader-follower ----------------------------------------------------------------------------


@pytest.mark.parametrize("links", ["perfect", "heard"])
def test_leader_follower_centre_of_each_beta_is_its_predecessor(links: str) -> None:
    """field-line: alpha (robot 0) steers to the path's formation; robot i > 0 steers to a
    line formation (R* = spacing, pulled in only) centred on robot i - 1, as robot i last
    heard it with comms, as it is with perfect links."""
    perfect = ("comms.period=0", "comms.gps_sigma=0") if links == "perfect" else ()
    spec = spec_of("field-line", perfect)
    assert spec.leader_follower is not None and spec.leader_follower.order == (0, 1, 2)
    eng = Engine(spec)
    active = np.ones(3, dtype=bool)
    known = np.full(3, 3)
    heard = np.array([[1.0, 2.0], [-8.0, 3.0], [-17.0, 1.0]])
    eng.net.exchange(0.0, heard, active)
    eng.hear(0.0, heard, active)
    now = heard + np.array([[3.0, 1.0], [2.0, -1.0], [0.5, 0.5]])  # they have moved since
    t = 20.0
    tg = eng.targets(t, now, active, known, None)
    pred = now if links == "perfect" else heard
    np.testing.assert_array_equal(tg.center[0], spec.center.position(t))
    np.testing.assert_array_equal(tg.center[1], pred[0])
    np.testing.assert_array_equal(tg.center[2], pred[1])
    assert tg.heading[0] == spec.center.heading(t)
    np.testing.assert_array_equal(tg.center_velocity[1:], 0.0)  # no feedforward for betas
    assert np.all(tg.line[1:])
    R = np.broadcast_to(tg.fp.R_star, (3,))
    assert R[0] == 3.0 and np.all(R[1:] == spec.leader_follower.spacing)
    assert tg.record.R_star == 3.0  # formation.parquet records alpha's formation


def test_field_line_betas_trail_their_predecessors_within_R_out() -> None:
    """Each beta within about R_out = spacing + dR = 11 m of its predecessor, behind it along
    the direction of travel, over the last 60 s (the centre stops at 260 s).

    Measured (seed 0, dt 0.1): distances 7.5-11.76 m ((28) alone; 11.44 m with the
    centre-velocity term), cos(link, travel) >= 0.98.
    """
    tr = run("field-line", FAST)
    last = tr.t >= tr.t[-1] - 60.0
    phi = tr.formation["phi"][last]
    travel = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    r_out = 10.0 + 1.0
    for i in (1, 2):
        link = tr.pos[last, i - 1] - tr.pos[last, i]  # from beta to its predecessor
        dist = np.hypot(link[:, 0], link[:, 1])
        assert dist.max() <= r_out + 1.0, (i, dist.max())
        assert dist.min() >= 0.5 * 10.0
        cos = np.sum(link * travel, axis=-1) / dist
        assert cos.min() > 0.9, (i, cos.min())  # behind, along the direction of travel
    assert M.collisions(tr) == 0


# -- feedforward --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1])
def test_without_feedforward_the_swarm_lags_behind_the_centre(seed: int) -> None:
    """paper-influx read with gamma = B / A, with center.feedforward = false ((28) alone)
    shows Section VI-C's observation: the robots trail the moving centre, and some end
    outside the band behind it; with the centre-velocity term all are in the band, gathered
    at the front (N_perp flow). (As printed, gamma read as in (4), Table III holds without it.)

    Measured (seeds 0-3, dt 0.1, t >= 200 s, 5 robots): mean formation-frame x of the robots
    +8.6 to +9.0 m with feedforward, -8.1 to -10.5 m without; band fraction 1 against
    0.68-0.8 (final: 1 against 0.6-0.8, the robots out at x = -13 to -14.5 m, r > R_out);
    center_lag NaN without feedforward (never settles).
    """
    ratio = (*FAST, "formation.reading.gamma=ratio")
    on = run("paper-influx", (*ratio, "center.feedforward=true"), seed)
    off = run("paper-influx", (*ratio, "center.feedforward=false"), seed)
    late = on.t >= 200.0
    assert np.array_equal(on.t, off.t)

    def mean_x(tr: Trajectory) -> float:
        fr = tr.formation_frame()[late]
        act = tr.active[late]
        return float(np.mean([fr[k, act[k], 0].mean() for k in range(fr.shape[0])]))

    assert mean_x(on) > 5.0
    assert mean_x(off) < -5.0
    assert mean_x(on) - mean_x(off) > 12.0
    assert np.all(M.band_fraction(on)[late] == 1.0)
    assert M.band_fraction(off)[late].mean() <= 0.85
    assert M.band_fraction_final(on) == 1.0
    assert M.band_fraction_final(off) <= 0.8
    # who is out of the band at the end: behind the centre, beyond R_out
    r = off.elliptic_distance()[-1]
    x = off.formation_frame()[-1, :, 0]
    r_in, r_out = (b[-1] for b in off.band())
    out = off.active[-1] & ((r < r_in) | (r > r_out))
    assert out.any() and np.all(x[out] < 0.0) and np.all(r[out] > r_out)
    assert math.isfinite(M.center_lag(on)) and math.isnan(M.center_lag(off))
    # as the scenario runs it, gamma read as printed in (4): (28) alone holds Table III
    assert M.band_fraction_final(run("paper-influx", FAST, seed)) == 1.0


# -- large swarms: the k-d tree neighbour search --------------------------------------------

LARGE = (
    "swarm.n_robots=500",
    "init.spread=60",
    "swarm.sensing_radius=10",
    "sim.duration=2",
    "sim.dt=0.1",
)


def test_large_swarm_uses_the_kdtree_and_matches_the_dense_search(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert backends_mod.DENSE_LIMIT < 500
    calls = []
    real = backends_mod.kdtree_pairs

    def spy(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(backends_mod, "kdtree_pairs", spy)
    auto = simulate("paper-circle", LARGE)
    n_auto = len(calls)
    dense = simulate("paper-circle", (*LARGE, 'sim.search="dense"'))
    n_dense = len(calls) - n_auto
    kdtree = simulate("paper-circle", (*LARGE, 'sim.search="kdtree"'))
    assert n_auto >= 20 and n_dense == 0 and len(calls) - n_auto == n_auto  # once a step
    assert np.abs(dense.pos[-1] - dense.pos[0]).max() > 1.0  # the robots moved
    pairs = real(dense.pos[0], np.ones(500, dtype=bool), 10.0)
    assert pairs[1].size > 500  # and they had neighbours to avoid
    np.testing.assert_allclose(auto.pos, dense.pos, rtol=0, atol=1e-9)
    np.testing.assert_allclose(auto.heading, dense.heading, rtol=0, atol=1e-9)
    np.testing.assert_allclose(auto.speed, dense.speed, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(auto.pos, kdtree.pos)


def test_small_swarm_can_use_the_kdtree_and_gets_the_same_run() -> None:
    a = simulate("paper-circle", (*FAST, "sim.duration=10", 'sim.search="kdtree"'))
    b = run("paper-circle", (*FAST, "sim.duration=10"))
    np.testing.assert_allclose(a.pos, b.pos, rtol=0, atol=1e-9)

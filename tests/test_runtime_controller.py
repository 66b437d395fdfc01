"""The process runtime's controller lays out only the robots it hears: its decisions are those
of the whole-swarm layout it replaced (the simulator's engine and reference step over all N
robots, only this one active), over random swarms, members heard, centres and scenarios."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import swarmband
from swarmband.runtime.controller import CenterFix, Decision, RobotController, supported
from swarmband.sim import Engine
from swarmband.sim.backends import Heard, NumpyStep, Snapshot
from swarmband.sim.stages import Pose, Sight
from swarmband.workflow import prepare

BUILTIN = Path(swarmband.__file__).parent / "scenarios" / "builtin"


class WholeSwarm:
    """The controller as it was: the simulator's Snapshot of the whole swarm (N robots, only
    this one active) handed to the reference step, every step."""

    def __init__(self, spec: Any, robot: int) -> None:
        n = spec.swarm.n
        self.spec, self.robot, self.n = spec, robot, n
        self._engine = Engine(spec)
        self._step = NumpyStep(spec)
        self._gain = float(np.broadcast_to(spec.swarm.gain, (n,))[robot])
        obs = spec.obstacles
        self._obstacles = obs if obs is not None and obs.k else None
        self._active = np.zeros(n, dtype=bool)
        self._active[robot] = True
        self._last = np.array(spec.swarm.init_pos, dtype=np.float64)

    def decide(
        self, t: float, own: np.ndarray, heard: dict[int, Any], center: CenterFix | None
    ) -> Decision:
        spec, n, me = self.spec, self.n, self.robot
        heading = np.zeros(n)
        fresh = np.zeros(n, dtype=bool)
        for j, (x, y, h) in heard.items():
            if 0 <= j < n and j != me:
                self._last[j] = (x, y)
                heading[j] = h
                fresh[j] = True
        fixes = self._last.copy()
        fixes[me] = own[:2]
        heading[me] = own[2]
        fresh[me] = True
        n_known = int(fresh.sum())
        known = np.full(n, n_known, dtype=np.int64)
        fix = (
            None
            if center is None
            else ((center.x, center.y), center.phi, np.array([center.vx, center.vy]))
        )
        eng = self._engine
        at = eng.path_pose(t)
        if fix is not None:
            at = Pose(center=fix[0], heading=fix[1], velocity=fix[2])
        steer = eng.formations(t, known, at, self._active)
        sight = Sight(t=t, own=fixes, active=self._active, members=fresh, table=None)
        for stage in eng.stages:
            steer = stage(steer, sight)
        tg = steer.targets
        obs = self._obstacles
        perp = 1.0 if spec.plan.perp_on(t) else 0.0
        snap = Snapshot(
            t=t, fixes=fixes, active=self._active, targets=tg, perp=perp,
            obstacles=None if obs is None else obs.at(t),
            heard=Heard(positions=fixes, fresh=fresh),
            obstacle_radii=None if obs is None else obs.radius,
            obstacle_kappa=None if obs is None else obs.kappa,
        )
        state = np.zeros((n, 4))
        state[:, :2] = fixes
        state[:, 2] = heading
        state[me] = own
        u = np.array(self._step.commands(snap, state)[me], dtype=np.float64)
        if spec.feedforward:
            cv = np.asarray(tg.center_velocity, dtype=np.float64).reshape(-1, 2)
            u = u + cv[0 if cv.shape[0] == 1 else me] / self._gain
        if not np.all(np.isfinite(u)):
            u = np.zeros(2)
        f = tg.record
        return Decision(u, n_known, float(f.R_star), float(f.dR_avoid))


def _runnable() -> list[str]:
    names = []
    for p in sorted(BUILTIN.glob("*.toml")):
        try:
            supported(prepare(p.stem).spec)
        except ValueError:
            continue
        names.append(p.stem)
    return names


#: Every built-in the runtime runs, and what only an override reaches: the kd-tree neighbour
#: search (chosen above 400 robots), the printed square-root S_avoid, the centre's radio with
#: losses, a scheduled change of formation.
CASES: list[tuple[str, dict[str, Any]]] = [(name, {}) for name in _runnable()] + [
    ("paper-circle", {"swarm.n_robots": 450, "init.spread": 120.0}),
    ("even-circle", {"swarm.n_robots": 30, "sim.search": "kdtree"}),
    ("paper-circle", {"formation.reading.avoid": "sqrt"}),
    ("field-ellipse", {"comms.loss": 0.3, "comms.latency": 0.3}),
    ("even-influx", {"center.broadcast": True, "comms.loss": 0.2}),
    ("even-surfaces", {"formation.dR_avoid": 8.0}),  # re-chosen on each ring for its count
]


def _walk(
    spec: Any, robot: int, rng: np.random.Generator, steps: int
) -> list[tuple[float, np.ndarray, dict[int, tuple[float, float, float]], CenterFix | None]]:
    """Random inputs of ``steps`` decisions at increasing times: the swarm near its start
    (moved, turned), a random share of the members heard (with ids that are not members,
    and its own), now and then a member exactly where the robot is, a heard centre or none."""
    n = spec.swarm.n
    base = spec.swarm.init_pos
    t = float(rng.uniform(0.0, 0.5 * spec.duration))
    out = []
    for _ in range(steps):
        t += float(rng.uniform(0.0, 2.0))
        pos = base + rng.normal(0.0, 2.0, (n, 2))
        obs = spec.obstacles
        if obs is not None and obs.k and rng.random() < 0.6:  # the robot by an obstacle
            k = int(rng.integers(obs.k))
            near = obs.at(t)[k] + rng.normal(0.0, float(obs.radius[k]) + 4.0, 2)
            pos += near - pos[robot]
        hdg = rng.uniform(-math.pi, math.pi, n)
        own = np.array([pos[robot, 0], pos[robot, 1], hdg[robot], rng.uniform(0.0, 1.0)])
        share = rng.uniform(0.0, 1.0)
        heard = {
            int(j): (float(pos[j, 0]), float(pos[j, 1]), float(hdg[j]))
            for j in range(n) if j != robot and rng.random() < share
        }  # fmt: skip
        if heard and rng.random() < 0.2:  # a member at the very position (E23's tie-break)
            j = next(iter(heard))
            heard[j] = (float(own[0]), float(own[1]), heard[j][2])
        if rng.random() < 0.3:  # not members: ignored
            heard[n + 3] = (0.0, 0.0, 0.0)
            heard[robot] = (1.0, 1.0, 0.0)
        center = None
        if rng.random() < 0.5:
            c = rng.normal(0.0, 20.0, 2)
            v = rng.normal(0.0, 0.5, 2)
            center = CenterFix(float(c[0]), float(c[1]), float(rng.uniform(-3, 3)), *map(float, v))
        out.append((t, own, heard, center))
    return out


def _compare(spec: Any, seed: int) -> None:
    """Three robots' decisions, six steps each, from both layouts, on the same inputs."""
    n = spec.swarm.n
    rng = np.random.default_rng(seed)
    robots = rng.choice(n, size=min(n, 3), replace=False)
    exact = n <= 400 and spec.search != "kdtree"  # the same sums in the same order
    for robot in (int(r) for r in robots):
        new, old = RobotController(spec, robot), WholeSwarm(spec, robot)
        for t, own, heard, center in _walk(spec, robot, rng, steps=6):
            got, want = new.decide(t, own, heard, center), old.decide(t, own, heard, center)
            where = (robot, t)
            assert (got.n_known, got.R_star, got.dR_avoid) == (
                want.n_known, want.R_star, want.dR_avoid
            ), where  # fmt: skip
            if exact:
                np.testing.assert_array_equal(got.u, want.u, err_msg=str(where))
            else:  # the k-d tree lists the pairs in its own order: rounding only
                np.testing.assert_allclose(
                    got.u, want.u, rtol=1e-12, atol=1e-12, err_msg=str(where)
                )


@pytest.mark.parametrize(("name", "ov"), CASES, ids=[f"{n}{'+' if o else ''}" for n, o in CASES])
def test_decisions_are_the_whole_swarm_layouts(name: str, ov: dict[str, Any]) -> None:
    _compare(prepare(name, ov).spec, seed=len(name) + 7 * len(ov))


def test_decisions_follow_a_scheduled_change_as_before(tmp_path: Path) -> None:
    """A formation set by an event (kind 'set') and one re-chosen by dR_avoid_fill."""
    text = (BUILTIN / "paper-circle.toml").read_text()
    text += '\n[[events]]\ntime = 20.0\nkind = "set"\nvalues = { R_star = 20.0 }\n'
    path = tmp_path / "set.toml"
    path.write_text(text)
    spec = prepare(str(path), {"formation.dR_avoid_fill": 0.9}).spec
    assert spec.plan.changes and spec.plan.dR_avoid_fill is not None
    _compare(spec, seed=3)


def test_the_cases_cover_what_the_runtime_runs() -> None:
    """The comparison reaches every kind of term the controller has: the even mode (closed
    and arc), several surfaces (even and not), obstacles, a leader-follower line, the
    centre's radio, formations re-chosen for the members known (scheduled changes: above)."""
    specs = [prepare(name, ov).spec for name, ov in CASES]
    assert any(s.plan.even is not None and s.plan.even.arc_fraction is None for s in specs)
    assert any(s.plan.even is not None and s.plan.even.arc_fraction is not None for s in specs)
    assert any(s.surfaces is not None and s.plan.even is not None for s in specs)
    assert any(s.surfaces is not None and s.plan.even is None for s in specs)
    assert any(s.obstacles is not None and s.obstacles.k for s in specs)
    assert any(s.leader_follower is not None for s in specs)
    assert any(s.center_broadcast and s.comms.loss > 0 for s in specs)
    assert any(s.plan.stages for s in specs)


def test_a_decision_costs_what_it_hears_not_the_swarm() -> None:
    """One robot hearing 8 members decides about as fast among 10 robots as among 5000 (the
    whole-swarm layout took milliseconds there, 10 times its time among 10)."""

    def cost(n: int) -> float:
        spec = prepare("paper-circle", {"swarm.n_robots": n, "init.spread": 6.0 * n**0.5}).spec
        ctl = RobotController(spec, 0)
        pos = spec.swarm.init_pos
        near = np.argsort(np.hypot(*(pos - pos[0]).T))[1:9]
        heard = {int(j): (float(pos[j, 0]), float(pos[j, 1]), 0.0) for j in near}
        own = ctl.start_pose()
        times = []
        for k in range(60):
            t0 = time.perf_counter()
            ctl.decide(0.05 * k, own, heard, None)
            times.append(time.perf_counter() - t0)
        return min(times[10:])  # the least: what a busy machine leaves of it

    small, large = cost(10), cost(5000)
    assert large < 2.0 * small + 2e-4, (small, large)

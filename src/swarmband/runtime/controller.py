"""One robot's decision in the process runtime, computed by the simulator's own functions.

An agent knows its own pose, the last positions it heard from the members it believes alive,
and the last centre broadcast. :class:`RobotController` lays that out as the simulator's
:class:`~swarmband.sim.backends.Snapshot` of the whole swarm, with only this robot active, and
asks the reference step backend (:class:`~swarmband.sim.backends.NumpyStep`) for its command:
the same formation choice (R*, dR_avoid re-chosen from the members known, Table III), the same
field (28)/(30) or even-spacing command, the same repulsion and contact guard. Only the centre
differs: it is the one the robot last heard (Section VI-A), not the exact path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.sim import Engine, RunSpec
from swarmband.sim.backends import Heard, NumpyStep, Snapshot

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CenterFix:
    """The formation centre as last broadcast: position (m), heading phi (rad), velocity
    (m/s)."""

    x: float
    y: float
    phi: float
    vx: float = 0.0
    vy: float = 0.0


@dataclass(frozen=True)
class Decision:
    """What a robot decided in one control step.

    Attributes:
        u: ``[2]`` the field vector (world frame, before the vehicle model), with the
            centre's motion fed forward where the scenario does (Section VI-C).
        n_known: the members it counted, itself included.
        R_star, dR_avoid: the formation it chose for them.
    """

    u: Array
    n_known: int
    R_star: float
    dR_avoid: float


def supported(spec: RunSpec) -> None:
    """Refuse what the process runtime does not run: a convoy escort.

    Raises:
        InvalidInput: naming the scenario's key.
    """
    if spec.convoy is not None:
        raise InvalidInput("[convoy]: the process runtime does not run a convoy escort yet")


class RobotController:
    """Robot ``robot``'s controller over a :class:`~swarmband.sim.RunSpec`.

    Args:
        spec: the run, as built from the scenario (every agent builds the same one).
        robot: this robot's id, ``0 <= robot < spec.swarm.n``.
    """

    def __init__(self, spec: RunSpec, robot: int) -> None:
        supported(spec)
        n = spec.swarm.n
        if not (0 <= robot < n):
            raise InvalidInput(
                f"robot = {robot} is not allowed: the scenario has robots 0..{n - 1}"
            )
        self.spec = spec
        self.robot = robot
        self.n = n
        self._engine = Engine(spec)  # its formation choice (cached per member count)
        self._step = NumpyStep(spec)
        self._gain = float(np.broadcast_to(spec.swarm.gain, (n,))[robot])
        obs = spec.obstacles if spec.obstacles is not None and spec.obstacles.k else None
        self._obstacles = obs
        self._active = np.zeros(n, dtype=bool)
        self._active[robot] = True
        # Where each member was last heard (at first: where the scenario starts it). A
        # leader-follower beta steers to its predecessor's, heard or not.
        self._last = np.array(spec.swarm.init_pos, dtype=np.float64)

    def decide(
        self,
        t: float,
        own: Array,
        heard: dict[int, tuple[float, float, float]],
        center: CenterFix | None,
    ) -> Decision:
        """The command from what this robot knows at scenario time ``t`` (s).

        Args:
            own: ``[4]`` its own state ``(x, y, heading, speed)`` as it measures it.
            heard: the members it believes alive (itself excluded): id -> ``(x, y, heading)``
                as last heard.
            center: the centre it last heard; None: the scenario's own path at ``t`` (a
                robot that has heard no centre yet steers to where the path starts).

        Returns:
            The :class:`Decision`.
        """
        spec, n, me = self.spec, self.n, self.robot
        heading = np.zeros(n)
        fresh = np.zeros(n, dtype=bool)
        for j, (x, y, h) in heard.items():
            if 0 <= j < n and j != me:
                self._last[j] = (x, y)
                heading[j] = h
                fresh[j] = True
        fixes = self._last.copy()  # only the fresh ones are neighbours; see __init__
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
        tg = self._engine.targets(
            t, fixes, self._active, known, None, center_fix=fix, members=fresh
        )
        obs = self._obstacles
        perp = 1.0 if spec.plan.perp_on(t) else 0.0
        snap = Snapshot(
            t, fixes, self._active, tg, perp,
            None if obs is None else obs.at(t), Heard(fixes, fresh),
            None if obs is None else obs.radius, None if obs is None else obs.kappa,
        )  # fmt: skip
        state = np.zeros((n, 4))
        state[:, :2] = fixes
        state[:, 2] = heading
        state[me] = own
        u = np.array(self._step.commands(snap, state)[me], dtype=np.float64)
        if spec.feedforward:  # the paper's remedy for lag (Section VI-C), as the simulator
            cv = np.asarray(tg.center_velocity, dtype=np.float64).reshape(-1, 2)
            u = u + cv[0 if cv.shape[0] == 1 else me] / self._gain
        if not np.all(np.isfinite(u)):  # never hand a vehicle NaN: stand still instead
            u = np.zeros(2)
        f = tg.record
        return Decision(u, n_known, float(f.R_star), float(f.dR_avoid))

    def start_pose(self) -> Array:
        """``[4]`` where the scenario starts this robot: ``(x, y, heading, 0)``."""
        sw = self.spec.swarm
        p = sw.init_pos[self.robot]
        return np.array([p[0], p[1], sw.init_heading[self.robot], 0.0])

    def join_time(self) -> float:
        """Seconds into the run at which this robot joins (0: from the start)."""
        return float(self.spec.swarm.membership.join_time[self.robot])

    def fail_time(self) -> float:
        """Seconds into the run at which the scenario has this robot fail (inf: never)."""
        v = float(self.spec.swarm.membership.fail_time[self.robot])
        return v if math.isfinite(v) else math.inf

"""One robot's decision in the process runtime, computed by the simulator's own functions over
the robots it hears.

An agent knows its own pose, the last positions it heard from the members it believes alive,
and the last centre broadcast. :class:`RobotController` lays out only those: itself and the
members it heard, in the order of their ids (m robots, not the swarm's N), and computes its
command as the simulator's reference step (:class:`~swarmband.sim.backends.NumpyStep`) does
for a swarm in which only this robot is active: the same formation choice (R*, dR_avoid
re-chosen from the members known, Table III), the same field (28)/(30) or even-spacing
command, the same repulsion and contact guard. Its cost per step grows with the members it
hears, not with N. Only the centre differs: it is the one the robot last heard (Section VI-A),
not the exact path.

:class:`LocalStep` is the one place that uses the simulator's parts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields.combined import feedforward
from swarmband.sim import RunSpec
from swarmband.sim.backends import Heard, NumpyStep, Snapshot
from swarmband.sim.dispersion import DISPERSED
from swarmband.sim.radio import CenterRadio
from swarmband.sim.stages import Formations, PathPose, Pose, Sight, target_stages
from swarmband.sim.targets import Targets

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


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
    """Refuse what the process runtime does not run: a convoy escort, N_perp switched off by
    the whole swarm's dispersion.

    Raises:
        InvalidInput: naming the scenario's key.
    """
    if spec.convoy is not None:
        raise InvalidInput("[convoy]: the process runtime does not run a convoy escort yet")
    if spec.plan.perp_until == DISPERSED:
        raise InvalidInput(
            f"formation.perp_until = '{DISPERSED}' is not allowed in the process runtime: the "
            "test looks at the whole swarm, which no robot sees; give a time in seconds"
        )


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
        self._step = LocalStep(spec, robot)
        self._gain = float(np.broadcast_to(spec.swarm.gain, (n,))[robot])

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
        n, me = self.n, self.robot
        self._step.hear(heard)
        # Itself and the members it heard, in the order of their ids (the simulator's order:
        # the even mode breaks ties between coincident robots by it).
        ids = sorted({int(j) for j in heard if 0 <= j < n and j != me} | {me})
        mine = ids.index(me)
        poses = np.array([own[:3] if j == me else heard[j] for j in ids], dtype=np.float64)
        fix = (
            None
            if center is None
            else ((center.x, center.y), center.phi, np.array([center.vx, center.vy]))
        )
        rows = np.asarray(ids, dtype=np.intp)
        tg = self._step.targets(t, rows, mine, np.ascontiguousarray(poses[:, :2]), fix)
        u = self._step.command(t, rows, mine, poses, tg)
        if self.spec.feedforward:  # the paper's remedy for lag (Section VI-C), as the simulator
            cv = np.asarray(tg.center_velocity, dtype=np.float64).reshape(-1, 2)
            u = u + feedforward(cv[0 if cv.shape[0] == 1 else mine], self._gain)
        if not np.all(np.isfinite(u)):  # never hand a vehicle NaN: stand still instead
            u = np.zeros(2)
        f = tg.record
        return Decision(u, len(ids), float(f.R_star), float(f.dR_avoid))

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


# -- the simulator's parts -----------------------------------------------------------------


class LocalStep:
    """The simulator's step for robot ``robot`` over the m robots it hears (rows ``rows``, in
    id order, its own at ``mine``), with only itself active: the engine's targets phase, its
    stages (:mod:`swarmband.sim.stages`) over those m rows (:meth:`targets`), and the
    reference step's command phase over them (:meth:`command`), for its row of the whole
    swarm. The others' rows are never read into its command."""

    def __init__(self, spec: RunSpec, robot: int) -> None:
        self.spec, self.me = spec, robot
        sw, cm = spec.swarm, spec.comms
        radio = (
            CenterRadio(sw.n, cm.period, cm.latency, cm.loss,
                        np.random.default_rng(np.random.SeedSequence([spec.seed, 7])))
            if spec.center_broadcast else None
        )  # fmt: skip
        self.path_pose = PathPose(spec)
        self.formations = Formations(spec)
        self.stages = target_stages(spec, radio)
        lf = spec.leader_follower
        self.pred: int | None = None  # a beta's predecessor: where it was last heard
        self.pred_pos = np.zeros(2)
        if lf is not None:
            if sorted(lf.order) != list(range(sw.n)):
                raise InvalidInput("leader_follower.order must list every robot once")
            at = lf.order.index(robot)
            self.pred = lf.order[at - 1] if at > 0 else None
            if self.pred is not None:
                self.pred_pos = np.array(sw.init_pos[self.pred], dtype=np.float64)
        self.reference = NumpyStep(spec)  # its command phase, over the m robots heard
        obs = spec.obstacles
        self.obstacles = obs if obs is not None and obs.k else None

    def hear(self, heard: dict[int, tuple[float, float, float]]) -> None:
        """Keep where the predecessor was last heard (a beta steers there, heard or not)."""
        if self.pred is not None and self.pred in heard:
            self.pred_pos = np.array(heard[self.pred][:2], dtype=np.float64)

    def pose(
        self, t: float, center_fix: tuple[tuple[float, float], float, Array] | None
    ) -> Pose:
        """The formation's pose: the path's at ``t``, or ``center_fix``
        ``((x, y), heading, velocity [2])``, the centre the robot heard."""
        if center_fix is None:
            return self.path_pose(t)
        (x, y), hdg, vel = center_fix
        return Pose(center=(x, y), heading=hdg, velocity=vel)

    def targets(
        self,
        t: float,
        rows: IntArray,
        mine: int,
        fixes: Array,
        center_fix: tuple[tuple[float, float], float, Array] | None,
    ) -> Targets:
        """The targets of the m robots heard (``rows`` ``[m]``, where they are ``fixes``
        ``[m, 2]``), as the engine's targets phase gives this robot's row: the plan's
        formation for the m members known, refined by the run's stages."""
        m = rows.shape[0]
        active = np.zeros(m, dtype=bool)
        active[mine] = True
        steer = self.formations(t, np.full(m, m, dtype=np.int64), self.pose(t, center_fix), active)
        sight = Sight(
            t=t, own=fixes, active=active, members=np.ones(m, dtype=bool), rows=rows,
            leads=np.broadcast_to(self.pred_pos, (m, 2)),  # only its own row is read
        )  # fmt: skip
        for stage in self.stages:
            steer = stage(steer, sight)
        return steer.targets

    def command(self, t: float, rows: IntArray, mine: int, poses: Array, tg: Targets) -> Array:
        """This robot's field vector (28)/(30), or the even mode's with its contact guard,
        ``[2]``, from the poses ``[m, 3]`` ``(x, y, heading)`` of the robots heard: the
        reference step's command phase over those m rows, only this robot's active."""
        m = rows.shape[0]
        fixes = np.ascontiguousarray(poses[:, :2])
        active = np.zeros(m, dtype=bool)
        active[mine] = True
        obs = self.obstacles
        snap = Snapshot(
            t=t, fixes=fixes, active=active, targets=tg,
            perp=1.0 if self.spec.plan.perp_on(t) else 0.0,
            obstacles=None if obs is None else obs.at(t),
            heard=Heard(positions=fixes, fresh=np.ones(m, dtype=bool)),
            obstacle_radii=None if obs is None else obs.radius,
            obstacle_kappa=None if obs is None else obs.kappa,
        )  # fmt: skip
        state = np.zeros((m, 4))
        state[:, :3] = poses  # the contact guard reads the headings
        u: Array = self.reference.commands(snap, state, rows)[mine]
        return u

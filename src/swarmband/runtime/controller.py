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
from swarmband.fields import FieldParams
from swarmband.fields.combined import feedforward
from swarmband.formations import Formation, Surfaces
from swarmband.sim import RunSpec
from swarmband.sim.backends import Heard, NumpyStep, Snapshot
from swarmband.sim.dispersion import DISPERSED
from swarmband.sim.radio import CenterRadio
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
        tg = self._step.targets(t, rows, mine, fix)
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


def _rows(fp: FieldParams, m: int) -> FieldParams:
    """One robot's formation constants as ``[m]`` arrays (the simulator's per-robot form)."""
    return FieldParams(*(np.full(m, float(np.ravel(x)[0])) for x in fp))


def _pick(fp: FieldParams, row: int) -> FieldParams:
    """The constants of one row, as the simulator's functions take them for that row."""
    return FieldParams(*(np.asarray(x)[row : row + 1] if np.ndim(x) else x for x in fp))


class LocalStep:
    """The simulator's step for robot ``robot`` over the m robots it hears (rows ``rows``, in
    id order, its own at ``mine``), with only itself active: what
    :meth:`swarmband.sim.Engine.targets` and :meth:`swarmband.sim.backends.NumpyStep.commands`
    compute for its row of the whole swarm. The command is the reference step's own command
    phase over the m rows (:meth:`command`); the targets are laid out here
    (:meth:`targets`), as the engine's targets phase lays them out over all N robots.

    The simulator's terms that are per robot there (a leader-follower line, the centre over
    the radio, several surfaces) are ``[m]`` arrays here, every row this robot's own (only its
    row is active: the others' rows are never read into its command).
    """

    def __init__(self, spec: RunSpec, robot: int) -> None:
        self.spec, self.me = spec, robot
        sw, cm, plan = spec.swarm, spec.comms, spec.plan
        self._surfaces: dict[tuple[int, int], tuple[Surfaces, Formation, int]] = {}
        self.radio = (
            CenterRadio(sw.n, cm.period, cm.latency, cm.loss,
                        np.random.default_rng(np.random.SeedSequence([spec.seed, 7])))
            if spec.center_broadcast else None
        )  # fmt: skip
        lf = spec.leader_follower
        self.pred: int | None = None  # a beta's predecessor: where it was last heard
        self.pred_pos = np.zeros(2)
        self.alpha = lf.order[0] if lf is not None else None
        if lf is not None:
            if sorted(lf.order) != list(range(sw.n)):
                raise InvalidInput("leader_follower.order must list every robot once")
            at = lf.order.index(robot)
            self.pred = lf.order[at - 1] if at > 0 else None
            if self.pred is not None:
                self.pred_pos = np.array(sw.init_pos[self.pred], dtype=np.float64)
            self.beta: FieldParams = plan.base.replace(
                shape="line", R_star=lf.spacing, gamma=1.0, dR_in=lf.dR, dR_out=lf.dR,
                center=(0.0, 0.0), heading=0.0,
            ).field_params()  # fmt: skip
        self.reference = NumpyStep(spec)  # its command phase, over the m robots heard
        obs = spec.obstacles
        self.obstacles = obs if obs is not None and obs.k else None

    def hear(self, heard: dict[int, tuple[float, float, float]]) -> None:
        """Keep where the predecessor was last heard (a beta steers there, heard or not)."""
        if self.pred is not None and self.pred in heard:
            self.pred_pos = np.array(heard[self.pred][:2], dtype=np.float64)

    def formation(self, t: float, n_known: int) -> tuple[Formation, FieldParams]:
        """The plan's formation for ``n_known`` members and its constants (the plan caches
        them, for the simulator and the robots alike)."""
        return self.spec.plan.at(t, n_known)

    def surface(self, group: IntArray, mine: int) -> tuple[Surfaces, Formation, int]:
        """This robot's surface ``(surfaces, formation, count)``: its surface's formation
        (dR_avoid re-chosen by the even mode for the ``count`` members it hears there, itself
        included) placed as the simulator's :meth:`~swarmband.formations.Surfaces.steer`
        places it, for robot 0 of ``surfaces`` (k + 1 robots: itself, then one on each
        surface, as a Surfaces must have every surface followed); the formation as given."""
        sf = self.spec.surfaces
        assert sf is not None
        s = int(group[mine])
        even = self.spec.plan.even
        count = max(int(np.count_nonzero(group == s)), 1) if even is not None else 0
        got = self._surfaces.get((s, count))
        if got is None:
            f = sf.formations[s] if even is None else even.shaped(sf.formations[s], count)
            forms = tuple(f if k == s else g for k, g in enumerate(sf.formations))
            ones = Surfaces(forms, np.concatenate([[s], np.arange(sf.k)]).astype(np.intp))
            got = self._surfaces[(s, count)] = (ones, sf.formations[s], count)
        return got

    def centre(
        self, t: float, center_fix: tuple[tuple[float, float], float, Array] | None
    ) -> tuple[Array, float, Array]:
        """The formation's centre ``(position [2], heading, velocity [2])``: the path's at
        ``t``, or ``center_fix``, the one the robot heard."""
        if center_fix is not None:
            return np.asarray(center_fix[0], dtype=np.float64), center_fix[1], center_fix[2]
        path = self.spec.center
        p = path.position(t)
        vel = path.velocity(t) if path.t.shape[0] > 1 else np.zeros(2)
        return np.asarray((float(p[0]), float(p[1])), dtype=np.float64), path.heading(t), vel

    def steered(
        self, t: float, fp: FieldParams, line: bool, centre: tuple[Array, float, Array]
    ) -> tuple[FieldParams, bool, Array, float, Array]:
        """What this robot steers to before the surfaces, ``(fp, line, centre [2], heading,
        centre velocity [2])``: the formation of constants ``fp`` (a line or not) around the
        ``centre``, a beta's line around its predecessor, or the formation around the centre
        it received over the radio."""
        center, hdg, vel = centre
        if self.pred is not None:  # a beta: the line field (30) around its predecessor
            fp, line = self.beta, True
            center, hdg, vel = self.pred_pos, 0.0, np.zeros(2)
        if self.radio is not None:  # the centre of the newest broadcast it received
            path = self.spec.center
            sent = float(self.radio.heard(t)[self.me])
            center, hdg = np.array(path.position(sent)), float(path.heading(sent))
            vel = np.array(path.velocity(sent)) if path.t.shape[0] > 1 else np.zeros(2)
        return fp, line, center, hdg, np.asarray(vel, dtype=np.float64)

    def targets(
        self,
        t: float,
        rows: IntArray,
        mine: int,
        center_fix: tuple[tuple[float, float], float, Array] | None,
    ) -> Targets:
        """The formation terms of the m robots heard (``rows`` ``[m]``), as
        :meth:`~swarmband.sim.Engine.targets` gives this robot's row (recorded: the plan's
        formation for the m members known, around the path's centre or ``center_fix``)."""
        spec, m = self.spec, rows.shape[0]
        f, fp0 = self.formation(t, m)
        base = self.centre(t, center_fix)
        fp, line, center, hdg, vel = self.steered(t, fp0, f.is_line, base)
        # Which terms the simulator has per robot: the formation's for a leader-follower line
        # and several surfaces, the centre's for those and the centre over the radio.
        own_form = self.alpha is not None
        own_centre = own_form or self.radio is not None
        even, sf = spec.plan.even, spec.surfaces
        group: IntArray | None = None
        counted = (f, m)
        if sf is not None:  # (5): its own surface, around the centre
            group = sf.which[rows]
            ones, plain, count = self.surface(group, mine)
            fp, c, h, ln = ones.steer(center, hdg)
            fp, center, hdg, line = _pick(fp, 0), c[0], float(h[0]), bool(ln[0])
            counted, own_form, own_centre = (plain, count), True, True
        wall: Array | float = math.inf
        reach = spec.swarm.sensing_radius
        own_reach: Array | float | None = None
        if even is not None:  # it listens (m + 1) even gaps of the members it counts
            g, k = counted
            reach = even.spacing_range([even.gap(g, k)], reach)
            own_reach = reach if sf is None else np.full(m, reach)
            if even.arc_fraction is not None:
                wall = even.walls(g, k) if sf is None else np.full(m, even.walls(g, k))
        lines: npt.NDArray[np.bool_] | bool = line
        if own_form:  # the simulator's per-robot terms, every row this robot's own
            fp, lines = _rows(fp, m), np.full(m, line)
        centers: Array = center
        headings: Array | float = hdg
        if own_centre:
            centers, headings = np.broadcast_to(center, (m, 2)), np.full(m, hdg)
            vel = np.broadcast_to(vel, (m, 2))
        return Targets(
            center=centers, heading=headings, fp=fp, line=lines, record=f, center_velocity=vel,
            record_center=(float(base[0][0]), float(base[0][1])), record_heading=base[1],
            uniform=not own_centre, wall=wall, spacing_range=reach, group=group,
            spacing_reach=own_reach,
        )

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

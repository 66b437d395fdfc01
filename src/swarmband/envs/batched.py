"""B swarms of one scenario stepped together on the compiled batched kernels, each with a
residual velocity per robot: what :func:`~swarmband.envs.vector_env` runs.

Where every robot stays active, positions are exact and heard at once and every robot steers
to one formation (:func:`swarmband.sim.backends.static_reason`), what a robot steers to is a
function of time alone: one template :class:`~swarmband.sim.Engine` lays out each step's
targets once (its membership, communication and targets phases, recorded per step as it
goes), and every swarm at that step reads them. The command and vehicle phases of all the
swarms are one kernel call (:meth:`swarmband.kernels.BatchedSwarms.advance`): the paper's
field (28)/(30), or the even mode with its contact guard (``swarmband.kernels._even``), for
one holonomic, unicycle or Ackermann fleet. With zero residuals swarm b follows the NumPy
reference's run of its own seed (tests/test_envs_vector.py: to 1e-9 m).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields.perimeter import ellipse_perimeters
from swarmband.sim import Engine, RunSpec
from swarmband.sim.backends import static_reason
from swarmband.sim.spacing import CRAWL, Guard

Array = npt.NDArray[np.float64]

#: Robots in all from which the even mode's batched step runs on the thread pool.
EVEN_PARALLEL_MIN = 2048


def batched_reason(spec: RunSpec) -> str | None:
    """Why the batched kernels cannot run ``spec`` (None: they can)."""
    reason = static_reason(spec, "the batched kernels", cars=True)
    if reason is not None:
        return reason
    if spec.center_broadcast:
        return "the batched kernels steer to the path's centre: not with center.broadcast"
    sw = spec.swarm
    uniform = {
        "gain": sw.fleet.gain, "max_speed": sw.fleet.max_speed,
        "vehicle_radius": sw.vehicle_radius,
    }  # fmt: skip
    for key, value in uniform.items():
        v = np.asarray(value, dtype=np.float64)
        if v.size > 1 and np.ptp(v) != 0.0:
            return f"the batched kernels take one swarm.{key} for every robot"
    return None


class _Step:
    """One step's targets, packed: ``pk [N_PARAMS]``, ``ev [N_EVEN]``, ``ff [2]``, and the
    formation's ``shape`` ``[5]`` (R*, gamma, dR_in, dR_out, dR_avoid)."""

    __slots__ = ("ev", "ff", "pk", "shape")

    def __init__(self, pk: Array, ev: Array, ff: Array, shape: Array) -> None:
        self.pk, self.ev, self.ff, self.shape = pk, ev, ff, shape


class BatchedSteps:
    """B swarms of ``spec`` (each from its own start), on the compiled batched kernels.

    Args:
        spec: the run (its seed lays out the template; every swarm's start is set by
            :meth:`start`).
        num_envs: B, >= 1.

    Raises:
        InvalidInput: a run the batched kernels cannot take (:func:`batched_reason`).
    """

    def __init__(self, spec: RunSpec, num_envs: int) -> None:
        from swarmband.kernels import BatchedSwarms
        from swarmband.kernels._even import N_EVEN
        from swarmband.kernels._pack import N_PARAMS
        from swarmband.kernels._threads import PARALLEL_MIN

        reason = batched_reason(spec)
        if reason is not None:
            raise InvalidInput(reason)
        self.spec, self.B, self.n = spec, int(num_envs), spec.swarm.n
        fleet = spec.swarm.fleet
        self.gain = float(np.asarray(fleet.gain, dtype=np.float64).reshape(-1)[0])
        even = spec.plan.even
        self.even = even
        self.closed = even is None or even.arc_fraction is None
        self.guard = None if even is None else Guard.of(even, fleet, spec.swarm.vehicle_radius)
        self.template = Engine(spec, backend="numpy")
        self.steps: list[_Step] = []
        self.k = np.zeros(self.B, dtype=np.int64)
        self._n_even = N_EVEN
        self._table: tuple[Array, ...] | None = None  # the steps' terms, [*, steps] each
        self._cols: tuple[Array, ...] | None = None  # and this step's, [*, B] each
        self._cols_k = self.k.copy()
        # The even mode costs some 20 times the paper's field a robot (its window, its
        # guard): the thread pool pays from fewer robots.
        least = PARALLEL_MIN if even is None else EVEN_PARALLEL_MIN
        self.parallel = self.B * self.n >= least
        # the swarms' state and their command and vehicle phases (each step's formations,
        # feedforward and even terms come from the template)
        self.swarms = BatchedSwarms(np.zeros((self.B, self.n, 4)), np.zeros(N_PARAMS),
                                    vehicle=fleet.params(fleet.kinds[0]),
                                    parallel=self.parallel)  # fmt: skip

    # -- the targets, laid out once per step ------------------------------------------

    def _lay_out(self, k: int) -> None:
        """The template's targets up to step k."""
        from swarmband.kernels._pack import pack_field_params

        spec, sw = self.spec, self.spec.swarm
        while len(self.steps) <= k:
            snap = self.template.snapshot(len(self.steps))
            self.template.record(snap)  # the formation's logs, as the run keeps them
            tg = snap.targets
            fp = tg.fp
            if not tg.uniform or np.ndim(fp.R_star) != 0 or np.shape(tg.center) != (2,):
                raise InvalidInput(
                    f"t = {snap.t:g} s: the robots steer to formations of their own, which the "
                    "batched kernels do not take (parallel_env runs it)"
                )
            pk = pack_field_params(fp, tg.center, tg.heading, sensing_radius=sw.sensing_radius,
                                   perp=snap.perp, flow=spec.plan.flow, line=tg.line)  # fmt: skip
            ev = np.zeros(self._n_even) if self.even is None else self._even_terms(snap)
            ff = np.asarray(tg.center_velocity, dtype=np.float64) / self.gain
            shape = np.array([fp.R_star, fp.gamma, fp.dR_in, fp.dR_out, fp.dR_avoid], dtype=float)
            self.steps.append(_Step(pk, ev, ff if spec.feedforward else np.zeros(2), shape))

    def _even_terms(self, snap: Any) -> Array:
        from swarmband.kernels._even import pack_even

        tg, even, guard = snap.targets, self.even, self.guard
        assert even is not None and guard is not None
        fp = tg.fp
        R, g = float(fp.R_star), float(fp.gamma)
        reach = tg.spacing_range if tg.spacing_reach is None else tg.spacing_reach
        top = float(np.max(guard.top_speed))
        cols = {
            "gamma": g, "dR_in": fp.dR_in, "dR_out": fp.dR_out,
            "P": float(ellipse_perimeters(R, g * R)), "cap": float(np.max(reach)),
            "wall": float(np.max(tg.wall)), "range": tg.spacing_range,
            "spin": snap.perp * self.spec.plan.flow, "gain": even.gain,
            "centring": even.centring, "circulation": even.circulation,
            "reverse": even.reverse, "approach": max(1.0, top / float(guard.gain[0])),
            "clearance": guard.clearance, "contact": guard.contact, "touch": guard.touch,
            "rate": guard.rate, "crawl": CRAWL, "vgain": float(guard.gain[0]),
            "brake": float(guard.brake[0]), "steered": float(guard.steered[0]),
            "turn": float(guard.turn_radius[0]), "back": float(guard.reverse[0]),
        }  # fmt: skip
        return pack_even(cols, 1)[:, 0]

    # -- the swarms ---------------------------------------------------------------------

    def start(self, b: int, state: Array) -> None:
        """Swarm b from step 0 at ``state`` ``[n, 4]``."""
        for c in range(4):
            self.cols[c][:, b] = state[:, c]
        self.k[b] = 0

    @property
    def cols(self) -> list[Array]:
        """The state columns ``(x, y, theta, v)``, ``[n, B]`` each."""
        return self.swarms.cols

    @property
    def state(self) -> Array:
        """``[B, n, 4]``."""
        return self.swarms.state

    def lay_out(self, steps: int) -> int:
        """The targets of the first ``steps`` steps laid out now (capped at the run's
        steps; a step's are laid out once for every swarm, when a swarm first reaches it):
        returns how many were laid out."""
        before = len(self.steps)
        self._lay_out(min(int(steps), self.spec.steps) - 1)
        self._table = None
        self._cols = None
        return len(self.steps) - before

    def _columns(self, k: npt.NDArray[np.int64] | None = None) -> tuple[Array, ...]:
        """``(pk [N_PARAMS, B], ev [N_EVEN, B], ff [2, B], shape [5, B])`` of every swarm's
        step ``k`` (None: its current one; kept until asked for other steps: a step and the
        observation after it read the same)."""
        k = self.k if k is None else k
        if self._cols is not None and np.array_equal(self._cols_k, k):
            return self._cols
        top = int(k.max())
        if self._table is None or self._table[0].shape[1] <= top:
            if len(self.steps) <= top:
                # Laid out ahead, doubling (the targets are a function of time alone): the
                # table is stacked again O(log steps) times, not once a step.
                ahead = max(top, 2 * len(self.steps), 64)
                self._lay_out(min(ahead, max(self.spec.steps, top)))
            self._table = tuple(np.stack([getattr(s, f) for s in self.steps], axis=1)
                                for f in ("pk", "ev", "ff", "shape"))  # fmt: skip
        self._cols = tuple(np.take(t, k, axis=1) for t in self._table)
        self._cols_k = k.copy()
        return self._cols

    def packed(self) -> tuple[Array, Array, Array]:
        """``(pk [N_PARAMS, B], ev [N_EVEN, B], ff [2, B])`` of every swarm's current step."""
        pk, ev, ff, _ = self._columns()
        return pk, ev, ff

    def shapes(self) -> Array:
        """``[B, 5]`` every swarm's formation shape this step (R*, gamma, dR_in, dR_out,
        dR_avoid)."""
        return self._columns()[3].T

    def step(self, residual: Array | None = None) -> None:
        """One step of every swarm, ``residual`` ``[B, n, 2]`` m/s added to each robot's
        command (None: zero)."""
        self._advance(residual, None)

    def step_observed(
        self, residual: Array | None, neighbours: int
    ) -> tuple[npt.NDArray[np.float32], Array]:
        """:meth:`step`, then :meth:`observe` of the new state, in one pass of the kernels
        (each task observes the swarms it has just moved)."""
        from swarmband.kernels._records import Look

        pk, _, _, shape = self._columns(self.k + 1)
        obs, terms = self._buffers(neighbours)
        look = Look(True, pk, shape, int(neighbours), *self._radii(), obs, terms)
        self._advance(residual, look)
        return obs, terms

    def _advance(self, residual: Array | None, look: Any) -> None:
        pk, ev, ff, _ = self._columns()
        res = np.zeros((2, self.n, self.B))
        if residual is not None:
            res[:] = np.transpose(np.asarray(residual, dtype=np.float64), (2, 1, 0)) / self.gain
        m = 1 if self.even is None else self.even.neighbours
        self.swarms.advance(pk, ff, float(self.spec.dt), even=self.even is not None,
                            neighbours=m, closed=self.closed, ev=ev, residual=res,
                            look=look)  # fmt: skip
        self.k += 1

    def _buffers(self, neighbours: int) -> tuple[npt.NDArray[np.float32], Array]:
        from swarmband.envs.layout import obs_dim

        obs = np.empty((self.B, self.n, obs_dim(neighbours)), dtype=np.float32)
        return obs, np.empty((3, self.B, self.n))

    def _radii(self) -> tuple[float, float]:
        """The sensing radius and the distance at which two robots touch (m)."""
        radius = np.asarray(self.spec.swarm.vehicle_radius, dtype=np.float64).reshape(-1)
        return float(self.spec.swarm.sensing_radius), 2.0 * float(radius[0])

    def observe(self, neighbours: int) -> tuple[npt.NDArray[np.float32], Array]:
        """``(obs [B, n, obs_dim] float32, terms [3, B, n])``: every robot's observation and
        reward terms (band, gap, contact) at the swarms' current steps, compiled
        (:func:`swarmband.envs.layout.observe` and :func:`~swarmband.envs.layout.score`)."""
        from swarmband.kernels import _observe
        from swarmband.kernels._records import State

        pk, _, _, shape = self._columns()
        obs, terms = self._buffers(neighbours)
        kern = _observe.env_observe if self.parallel else _observe.env_observe_serial
        kern(State(*self.cols), pk, shape, int(neighbours), *self._radii(), obs, terms)
        return obs, terms


def check_envs(num_envs: Any) -> int:
    """``num_envs`` as an int >= 1 (an :class:`InvalidInput` otherwise)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise InvalidInput(f"num_envs = {num_envs!r} is not allowed: an integer >= 1")
    return int(num_envs)

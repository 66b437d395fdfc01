"""Events of a run: members joining and failing, and formation changes at run time.

Section V-B: five robots join a swarm of five and the formation grows (Table III); the same
five fail later and the survivors, once they have heard nothing from them for a timeout,
return to the original parameters. Formation changes are also scheduled by time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from swarmband.errors import InvalidInput
from swarmband.fields import FieldParams
from swarmband.formations import Formation
from swarmband.sim.spacing import EvenSpacing

BoolArray = npt.NDArray[np.bool_]

#: The largest dR_avoid_fill, the share of the bound (29) that dR_avoid is re-chosen as.
DR_AVOID_FILL_MAX = 1.5


@dataclass(frozen=True)
class Membership:
    """When each robot takes part: ``join_time <= t < fail_time``.

    Attributes:
        join_time: ``[n]`` seconds (0: from the start).
        fail_time: ``[n]`` seconds (inf: never). A failed robot stops and stops broadcasting.
    """

    join_time: npt.NDArray[np.float64]
    fail_time: npt.NDArray[np.float64]

    @staticmethod
    def always(n: int) -> Membership:
        return Membership(np.zeros(n), np.full(n, np.inf))

    def active(self, t: float) -> BoolArray:
        return (self.join_time <= t + 1e-9) & (t + 1e-9 < self.fail_time)


@dataclass(frozen=True)
class ParameterChange:
    """At ``time`` seconds, set some formation parameters (by their schema names)."""

    time: float
    changes: dict[str, Any]


@dataclass(frozen=True)
class FormationPlan:
    """Which formation a robot steers to, given the time and how many members it knows of.

    Attributes:
        base: the formation at the start (its centre and heading are replaced by the path's).
        stages: member count -> parameter overrides, used while a robot believes the swarm
            has at least that many members (the largest such count wins): Table III's
            ``{10: {"R_star": 24}}`` over a base of R* = 12.
        changes: scheduled parameter changes, applied in time order on top of ``base``.
        perp: whether the N_perp band flow is on at the start.
        perp_until: seconds after which N_perp is switched off (Section V-A), or
            ``"dispersed"``: once the robots are equally dispersed, as Section V-A words it
            (:mod:`swarmband.sim.dispersion`; the engine tests it); None: never.
        flow: +1 towards the front of the formation, -1 towards its back.
        dR_avoid_fill: when set, dR_avoid is re-chosen every step as this fraction of the
            corrected bound (29) for the members known (re-choosing parameters as the swarm
            or the ellipse changes); None keeps the given dR_avoid.
        even: the even-spacing controller (``spacing = "even"``), which also caps dR_avoid
            at a fraction of the even gap for the members known; None: the paper's (28).
    """

    base: Formation
    stages: dict[int, dict[str, Any]] = field(default_factory=dict)
    changes: tuple[ParameterChange, ...] = ()
    perp: bool = True
    perp_until: float | str | None = None
    flow: float = 1.0
    dR_avoid_fill: float | None = None
    even: EvenSpacing | None = None
    # (changes applied, members known, shape override) -> what :meth:`at` hands out.
    _at: dict[tuple[Any, ...], tuple[Formation, FieldParams]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        fill = self.dR_avoid_fill
        if fill is not None and not (0 < fill <= DR_AVOID_FILL_MAX):
            raise InvalidInput(
                f"dR_avoid_fill = {fill!r} is not allowed: must be in (0, {DR_AVOID_FILL_MAX}]"
            )
        object.__setattr__(self, "changes", tuple(sorted(self.changes, key=lambda c: c.time)))

    def overrides(self, t: float, n_known: int) -> dict[str, Any]:
        """The parameter overrides in force at time t for a robot that knows n members."""
        out: dict[str, Any] = {}
        for c in self.changes:
            if c.time <= t + 1e-9:
                out.update(c.changes)
        eligible = [k for k in self.stages if k <= n_known]
        if eligible:
            out.update(self.stages[max(eligible)])
        return out

    def formation(
        self,
        t: float,
        n_known: int,
        center: tuple[float, float],
        heading: float,
        shape_override: dict[str, Any] | None = None,
    ) -> Formation:
        """The formation at time t for a robot that knows n members, around the centre."""
        ov = self.overrides(t, n_known)
        if shape_override:
            ov = {**ov, **shape_override}
        f = (
            self.base.replace(center=center, heading=heading, **ov)
            if ov
            else self.base.replace(center=center, heading=heading)
        )
        if self.dR_avoid_fill is not None and n_known >= 1:
            f = f.replace(dR_avoid=self.dR_avoid_fill * f.dR_avoid_max(max(n_known, 1)))
        if self.even is not None:
            f = self.even.shaped(f, n_known)
        return f

    def at(
        self, t: float, n_known: int, shape: dict[str, Any] | None = None
    ) -> tuple[Formation, FieldParams]:
        """The formation at time t for a robot that knows n members, centred at the origin
        with heading 0 (the step's pose is kept apart), and its field constants: computed
        once per count of scheduled changes applied, member count and ``shape`` override
        (the convoy's ellipse), then cached."""
        applied = sum(1 for c in self.changes if c.time <= t + 1e-9)
        key = (applied, n_known, tuple(sorted(shape.items())) if shape else None)
        got = self._at.get(key)
        if got is None:
            if len(self._at) > 4096:
                self._at.clear()
            f = self.formation(t, n_known, (0.0, 0.0), 0.0, shape)
            got = self._at[key] = (f, f.field_params())
        return got

    def perp_on(self, t: float) -> bool:
        """N_perp on at t by the schedule (``"dispersed"``: on until the engine sees the
        robots dispersed)."""
        until = self.perp_until
        return self.perp and (not isinstance(until, float | int) or t < until - 1e-9)


def stack_params(formations: list[Formation], index: npt.NDArray[np.intp]) -> FieldParams:
    """Per-robot field constants: ``formations[index[i]]`` for robot i, as ``[n]`` arrays."""
    cols = list(zip(*(f.field_params() for f in formations), strict=True))
    arrs = [np.asarray(c, dtype=np.float64)[index] for c in cols]
    return FieldParams(*arrs)


def clear_spot(
    p: npt.NDArray[np.float64], others: npt.NDArray[np.float64], gap: float
) -> npt.NDArray[np.float64]:
    """Where a joining robot appears: ``p`` ``[2]`` itself when nobody of ``others``
    ``[m, 2]`` is closer than ``gap`` metres, else the first clear point on rings of radius
    ``gap, 2 gap, ...`` around it (8 k points on the k-th ring, from +x counter-clockwise).

    A member that joins drives in from wherever it was; it cannot appear on top of a member
    that happens to stand at the start position drawn for it. Deterministic (no draw), so a
    run stays reproducible.
    """
    if others.shape[0] == 0 or gap <= 0:
        return p
    for k in range(0, 64):
        count = max(8 * k, 1)
        ang = 2.0 * np.pi * np.arange(count) / count
        cand = p + k * gap * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        d = np.hypot(cand[:, None, 0] - others[None, :, 0], cand[:, None, 1] - others[None, :, 1])
        ok = np.nonzero(np.all(d >= gap, axis=1))[0]
        if ok.size:
            out: npt.NDArray[np.float64] = cand[ok[0]]
            return out
    return p

"""How fast the formation is whole again after its membership changes (joins, failures)."""

from __future__ import annotations

import numpy as np

from swarmband.metrics._common import NAN
from swarmband.metrics.band import in_band
from swarmband.metrics.spacing import spacing_cv
from swarmband.sim.trajectory import Trajectory

#: The spacing_cv under which a ring counts as evenly spread again.
EVEN_CV = 0.05


def respread_time(traj: Trajectory, cv: float = EVEN_CV) -> float:
    """``respread_time``: the longest time, over the membership changes of the run, from a
    change until every active robot is in the band and ``spacing_cv <= cv`` (0.05).

    A change is a recorded step whose set of active robots differs from the step before
    (robots joined or failed since). Each change is measured up to the next one (or the
    end); NaN when the formation is not whole again before the next change or the end
    ("never") or nobody is ever active; 0 for a run whose membership never changes (nothing
    to spread again). The resolution is that of the recorded steps.
    """
    act = np.asarray(traj.active, dtype=np.bool_)
    if traj.n_steps == 0 or not act.any():
        return NAN
    changes = np.flatnonzero(np.any(act[1:] != act[:-1], axis=1)) + 1
    if changes.size == 0:
        return 0.0
    inside = in_band(traj)
    whole = np.all(inside == act, axis=1) & act.any(axis=1)
    ends = [*changes[1:].tolist(), traj.n_steps]
    worst = 0.0
    for k0, k1 in zip(changes.tolist(), ends, strict=True):
        found = None
        for k in range(k0, k1):
            if whole[k] and spacing_cv(traj, k) <= cv:
                found = k
                break
        if found is None:
            return NAN
        worst = max(worst, float(traj.t[found] - traj.t[k0]))
    return worst

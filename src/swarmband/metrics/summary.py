"""All the stable metrics of a run at once (the keys of ``metrics.json``)."""

from __future__ import annotations

from typing import Any

from swarmband.metrics._common import NAN
from swarmband.metrics.band import DEFAULT_THRESHOLD, band_fraction_final, settle_index
from swarmband.metrics.center import center_lag
from swarmband.metrics.respread import respread_time
from swarmband.metrics.separation import _nanmin, _scan
from swarmband.metrics.spacing import arc_coverage, arc_gap_ratio, front_fraction, spacing_cv
from swarmband.sim.trajectory import Trajectory

#: The stable metric names, in the order :func:`all_metrics` returns them.
METRIC_NAMES: tuple[str, ...] = (
    "band_fraction_final",
    "time_to_band",
    "min_separation",
    "min_separation_all",
    "collisions",
    "spacing_cv",
    "front_fraction",
    "center_lag",
    "time_to_band_all",
    "arc_gap_ratio",
    "arc_coverage",
    "respread_time",
)


def all_metrics(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> dict[str, float]:
    """Every metric of :data:`METRIC_NAMES`, keyed by its stable name, each as defined by the
    function of that name in :mod:`swarmband.metrics`.

    Values are Python floats (NaN where a metric is undefined: turning NaN into JSON ``null``
    is the caller's business), except ``collisions``, a Python int. ``threshold`` is the
    band fraction of ``time_to_band``, which ``min_separation`` and ``center_lag`` use too.
    The pairwise distances are computed in a single pass over the steps.
    """
    k = settle_index(traj, threshold)
    k_all = settle_index(traj, 1.0)
    sep, n_contacts = _scan(traj)
    return {
        "band_fraction_final": band_fraction_final(traj),
        "time_to_band": NAN if k is None else float(traj.t[k]),
        "min_separation": NAN if k is None else _nanmin(sep[k:]),
        "min_separation_all": _nanmin(sep),
        "collisions": n_contacts,
        "spacing_cv": spacing_cv(traj),
        "front_fraction": front_fraction(traj),
        "center_lag": center_lag(traj, threshold),
        "time_to_band_all": NAN if k_all is None else float(traj.t[k_all]),
        "arc_gap_ratio": arc_gap_ratio(traj),
        "arc_coverage": arc_coverage(traj),
        "respread_time": respread_time(traj),
    }


def surface_metrics(traj: Trajectory, threshold: float = DEFAULT_THRESHOLD) -> list[dict[str, Any]]:
    """Per surface of a formation of several (5): the surface's robots and parameters and
    :func:`all_metrics` of those robots against that surface alone; ``[]`` for one formation.

    :func:`all_metrics` of the whole run counts each robot in its own surface's band and
    keeps the worst surface's spacing.
    """
    sf = traj.surfaces()
    if sf is None:
        return []
    out = []
    for k, f in enumerate(sf.formations):
        out.append(
            {
                "surface": k,
                "robots": sf.members(k).tolist(),
                "shape": f.shape,
                "R_star": f.R_star,
                "gamma": f.gamma,
                "offset": list(f.center),
                "turn": f.heading,
                "metrics": all_metrics(traj.on_surface(k), threshold),
            }
        )
    return out

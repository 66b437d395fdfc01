"""Layer 9: ``swarmband tune``, the values of a scenario's keys that make its runs best.

>>> from swarmband.tune import run_tune
>>> r = run_tune("examples/tune-ellipse.toml", "studies/ellipse",
...              {"formation.dR_avoid": (1.0, 16.0), "formation.perp_until": (5.0, 60.0)},
...              minimize="spacing_cv", goals=["band_fraction_final>=0.9"],
...              trials=40)  # doctest: +SKIP
>>> r.best  # doctest: +SKIP

An Optuna study whose trials each run the scenario with their values over the seeds on the
sweep's Dask cluster (:mod:`swarmband.sweep`); the objective is a metric's mean over the
seeds, the goals are constraints (a trial that breaks one in any seed does not win). The
folder keeps the study (Optuna's journal storage), so the same call resumes it, and gets
``best.toml`` (the winner's whole scenario), ``trials.parquet``, ``summary.md`` and
``figures/``. Modules: :mod:`~swarmband.tune.space` (parameters, objective, ``tune.toml``),
:mod:`~swarmband.tune.study` (checking and running), :mod:`~swarmband.tune.report` (the
outputs).

Needs Optuna and Dask distributed (``pip install 'swarmband[tune]'``), imported only when a
study runs.
"""

from swarmband.tune.space import (
    Objective,
    Param,
    TuneError,
    TuneSpec,
    parse_objective,
    parse_param,
    parse_params,
)
from swarmband.tune.study import (
    Outcome,
    TuneOptions,
    TunePlan,
    TuneProgress,
    TuneResult,
    judge,
    plan_tune,
    run_tune,
)

__all__ = [
    "Objective",
    "Outcome",
    "Param",
    "TuneError",
    "TuneOptions",
    "TunePlan",
    "TuneProgress",
    "TuneResult",
    "TuneSpec",
    "judge",
    "parse_objective",
    "parse_param",
    "parse_params",
    "plan_tune",
    "run_tune",
]

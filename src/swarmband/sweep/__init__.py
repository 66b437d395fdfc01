"""Layer 8: many runs of a scenario on Dask, ``swarmband sweep``.

>>> from swarmband.sweep import run_sweep
>>> df = run_sweep("paper-circle", "sweeps/gamma", grid={"formation.gamma": [0.5, 0.8]},
...                seeds="0-19", overrides={"sim.duration": 30})  # doctest: +SKIP
>>> df.groupby("formation.gamma")["spacing_cv"].mean()  # doctest: +SKIP

Every combination of the grid's values (a cell) runs once per seed, as a Dask task that is
given the cell's scenario as the sweep resolved it (never the file, which may be edited
meanwhile), simulates it and returns the run's metrics. The folder gets
``runs.parquet`` (one row per run), ``sweep.toml`` (what it holds), ``summary.json`` and
``summary.md`` (per cell: runs, failures, mean and worst of each metric, and which goals
hold, ``goals=["spacing_cv<=0.05", "collisions<=0"]``) and ``figures/``;
``parts/`` keeps each run as it finishes, so that a sweep stopped at any point resumes
where it was. Modules: :mod:`~swarmband.sweep.spec` (settings, ``sweep.toml``),
:mod:`~swarmband.sweep.runner` (checking and running), :mod:`~swarmband.sweep.tasks` (what
a worker runs), :mod:`~swarmband.sweep.cluster` (the Dask client), :mod:`~swarmband.sweep.store`
(parts and ``runs.parquet``), :mod:`~swarmband.sweep.report` (summary and figures),
:mod:`~swarmband.sweep.goals` (which goals hold per cell).

Needs Dask distributed (``pip install 'swarmband[sweep]'``), imported only when a sweep
runs. A script that starts a local cluster must guard its work with
``if __name__ == "__main__":`` (the workers are new Python processes that import it).
"""

from swarmband.sweep.runner import (
    Notice,
    SweepOptions,
    SweepPlan,
    SweepProgress,
    plan_sweep,
    run_sweep,
    validate,
)
from swarmband.sweep.spec import (
    Cell,
    Goal,
    Run,
    SweepError,
    SweepSpec,
    parse_goal,
    parse_goals,
    parse_grid_item,
    parse_seeds,
    parse_set_item,
)

__all__ = [
    "Cell",
    "Goal",
    "Notice",
    "Run",
    "SweepError",
    "SweepOptions",
    "SweepPlan",
    "SweepProgress",
    "SweepSpec",
    "parse_goal",
    "parse_goals",
    "parse_grid_item",
    "parse_seeds",
    "parse_set_item",
    "plan_sweep",
    "run_sweep",
    "validate",
]

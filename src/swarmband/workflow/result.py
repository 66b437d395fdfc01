"""A run's result: its trajectory, metrics, figures, a table, and its run folder.

Like python-control's time responses, the result owns its export: ``result.metrics``,
``result.to_pandas()``, ``result.plot()``, ``result.write(DIR)``.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmband.errors import InvalidInput
from swarmband.formations import Formation
from swarmband.io import FIGURES, StagedFolder, write_data, write_metrics
from swarmband.io.runfolder import trajectory_columns
from swarmband.metrics import all_metrics
from swarmband.scenarios import Loaded, resolved_toml
from swarmband.sim import RunSpec, Trajectory

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

#: The figure kinds :meth:`RunResult.plot` draws.
PLOT_KINDS = ("snapshots", "parameters", "distances", "paths3d", "field")


@dataclass
class RunResult:
    """One simulated run of a scenario.

    Attributes:
        loaded: the scenario as loaded (with its source and the folder its file names are
            relative to).
        spec: what the engine ran.
        trajectory: what was recorded.
        log: what happened, in words (joins, failures, switches); :meth:`write` adds to it.
    """

    loaded: Loaded
    spec: RunSpec
    trajectory: Trajectory
    log: list[str] = field(default_factory=list)

    @property
    def interrupted(self) -> bool:
        """Whether the run stopped before its end (Ctrl-C, SIGTERM, a ``stop`` request)."""
        return bool(self.trajectory.meta.get("interrupted"))

    @property
    def name(self) -> str:
        return self.loaded.scenario.name or self.loaded.source

    @property
    def formation(self) -> Formation:
        """The scenario's (first) formation."""
        return self.loaded.scenario.formation.formation()

    @cached_property
    def metrics(self) -> dict[str, float]:
        """The stable metrics of the run (``swarmband.metrics.all_metrics``); empty for a run
        that recorded nothing."""
        return all_metrics(self.trajectory) if self.trajectory.n_steps else {}

    def scenario_toml(self) -> str:
        """The fully resolved scenario, file names made absolute: running it repeats the run."""
        return resolved_toml(
            self.loaded.scenario, seed=self.spec.seed, base_dir=self.loaded.base_dir
        )

    def to_pandas(self) -> pd.DataFrame:
        """The trajectory as one row per recorded step and robot: t, robot, x, y, heading,
        speed, active (the columns of trajectory.parquet). Needs pandas."""
        import pandas as pd

        return pd.DataFrame(trajectory_columns(self.trajectory))

    def plot(self, kind: str = "snapshots") -> Figure:
        """One figure of the run (Matplotlib, no screen needed).

        Args:
            kind: one of :data:`PLOT_KINDS`.

        Raises:
            ValueError: an unknown kind, or a run too short for it.
        """
        from swarmband import plot as P

        if kind not in PLOT_KINDS:
            raise InvalidInput(f"kind = {kind!r} is not allowed: must be one of {PLOT_KINDS}")
        tr = self.trajectory
        need = {"snapshots": 1, "field": 0}.get(kind, 2)
        if tr.n_steps < need:
            raise InvalidInput(
                f"kind = {kind!r} needs {need} recorded steps, the run has {tr.n_steps}"
            )
        if kind == "field":
            sf = tr.surfaces()
            if sf is not None and tr.n_steps:  # several surfaces (5): the first one's field
                return P.field_figure(tr.placed_surface(0), name=f"{self.name}, surfaces.0")
            return P.field_figure(self.formation, name=self.name)
        draw: dict[str, Callable[[Trajectory], Figure]] = {
            "snapshots": P.snapshots_figure,
            "parameters": P.parameters_figure,
            "distances": P.distances_figure,
            "paths3d": P.paths3d_figure,
        }
        return draw[kind](tr)

    def write(
        self,
        out: str | Path,
        *,
        force: bool = False,
        figures: bool = True,
        stage: StagedFolder | None = None,
        interruptible: Callable[[], AbstractContextManager[Any]] = contextlib.nullcontext,
    ) -> Path:
        """Write the run folder whole: beside ``out`` first, then moved
        there (:class:`swarmband.io.StagedFolder`), metrics.json last.

        Args:
            out: the run folder; it must be new or empty unless ``force``.
            force: replace the run folder at ``out``.
            figures: draw the figures (skipped for an interrupted run: ``swarmband plot``
                draws them later).
            stage: a staged folder made earlier for ``out`` (the command line makes it
                before the run, to check ``out`` first).
            interruptible: a context the figures are drawn in (the command line's lets a
                signal stop them); an interruption there drops the partial figures and marks
                the folder interrupted.

        Returns:
            ``out``.

        Raises:
            RunFolderError: ``out`` may not be written.
        """
        stage = stage if stage is not None else StagedFolder(out, force=force)
        tr = self.trajectory
        log = list(self.log)
        interrupted = self.interrupted
        try:
            write_data(stage.path, tr, self.scenario_toml())
            if figures and tr.n_steps and not interrupted:
                from swarmband.plot import draw_all  # Matplotlib only when figures are wanted

                try:
                    with interruptible():
                        draw_all(tr, stage.path / FIGURES, formation=self.formation)
                except KeyboardInterrupt:  # figures can be redrawn: drop the partial ones
                    shutil.rmtree(stage.path / FIGURES, ignore_errors=True)
                    (stage.path / FIGURES).mkdir()
                    interrupted = True
                    log.append("interrupted while drawing the figures; the data is complete")
            if interrupted and figures and tr.n_steps and not any((stage.path / FIGURES).iterdir()):
                log.append(f"figures not drawn: 'swarmband plot {out}' draws them")
            import swarmband

            write_metrics(
                stage.path, tr, self.metrics, swarmband.__version__,
                interrupted=interrupted, log=log,
            )  # fmt: skip
            self.log = log
            self.trajectory.meta["interrupted"] = interrupted
            return stage.commit()
        except BaseException:
            stage.discard()
            raise

    def figure_paths(self, out: str | Path) -> list[Path]:
        """The figures present in the run folder ``out``."""
        d = Path(out) / FIGURES
        return sorted(d.iterdir()) if d.is_dir() else []

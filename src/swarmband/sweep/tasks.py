"""What a Dask worker runs: one run of a sweep, and the snapshots of a cell's worst seed.

Plain functions of plain arguments (a cell's resolved scenario as TOML text, a seed), so
that they pickle by reference and run on any worker that has swarmband installed, and no
run reads the scenario file (edited meanwhile, or absent on the worker). They return what
the client keeps: a run's metrics (never its trajectory), or a PNG's bytes.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from swarmband.workflow import Prepared

#: Longest error message kept for a failed run.
MAX_ERROR = 500


def one_line(exc: BaseException) -> str:
    """An exception as one line: its message for bad input (a ``ValueError`` of ours, which
    names the key and value), else ``Type: message``."""
    from swarmband.errors import InvalidInput

    text = " ".join(str(exc).split())
    if not isinstance(exc, InvalidInput) or not text:
        text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return text if len(text) <= MAX_ERROR else text[: MAX_ERROR - 3] + "..."


def prepare_resolved(
    scenario: str, seed: int, source: str = "scenario", overrides: dict[str, Any] | None = None
) -> Prepared:
    """One run of a resolved scenario (:func:`swarmband.scenarios.resolved_toml`'s TOML: every
    key given, file names absolute), loaded and built as :func:`swarmband.workflow.prepare`
    does, with ``source`` (the sweep's scenario) as its name and in its errors, and
    ``overrides`` (``{"section.key": value}``) applied as ``--set`` applies them.

    Raises:
        ScenarioError: the text is not a valid scenario, or the run cannot be built.
    """
    from swarmband.scenarios import ScenarioError
    from swarmband.workflow import prepare

    # The loader reads files: the text is given one for the call, in a folder of its own.
    with tempfile.TemporaryDirectory(prefix="swarmband-run-") as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(scenario, encoding="utf-8")
        try:
            plan = prepare(str(path), overrides, seed=seed)
        except ScenarioError as e:
            named = source if e.source == str(path) else e.source
            raise ScenarioError(named, e.key, e.message, e.at) from None
    return replace(plan, loaded=replace(plan.loaded, source=source, base_dir=Path.cwd()))


def run_one(
    scenario: str,
    seed: int,
    run_dir: str | None = None,
    source: str = "scenario",
) -> dict[str, Any]:
    """Simulate one run and return its record; a run that fails returns its error instead
    of raising, so that one bad run does not stop the sweep.

    Args:
        scenario: the cell's fully resolved scenario, as TOML text (the sweep resolves it
            once; the file is never read again).
        seed: the run's seed.
        run_dir: write the run folder there (``--keep-runs``; replacing a run folder left
            by an interrupted sweep, never a folder with other files in it).
        source: the sweep's scenario (a built-in name or a file), named in errors.

    Returns:
        ``{"status": "ok" | "error", "error": str | None, "metrics": {...},
        "elapsed_s": float}``.
    """
    t0 = time.perf_counter()
    try:
        result = prepare_resolved(scenario, seed, source).run()
        metrics = dict(result.metrics)
        if run_dir is not None:
            result.write(run_dir, force=True, figures=False)
    except Exception as exc:  # recorded, not raised: the other runs go on
        return {
            "status": "error",
            "error": one_line(exc),
            "metrics": {},
            "elapsed_s": time.perf_counter() - t0,
        }
    return {
        "status": "ok",
        "error": None,
        "metrics": metrics,
        "elapsed_s": time.perf_counter() - t0,
    }


def snapshot_png(scenario: str, seed: int, title: str, source: str = "scenario") -> bytes:
    """Run one seed of a resolved scenario (as :func:`run_one`) again and draw its snapshots
    (:func:`swarmband.plot.snapshots_figure`) as PNG bytes, titled ``title``."""
    import io

    from swarmband.plot import snapshots_figure

    result = prepare_resolved(scenario, seed, source).run()
    fig = snapshots_figure(result.trajectory)
    fig.suptitle(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)  # as the run folders' figures
    return buf.getvalue()

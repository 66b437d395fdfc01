"""What a Dask worker runs: one run of a sweep, and the snapshots of a cell's worst seed.

Plain functions of plain arguments (names, dicts, ints), so that they pickle by reference
and run on any worker that has swarmband installed. They return what the client keeps: a
run's metrics (never its trajectory), or a PNG's bytes.
"""

from __future__ import annotations

import time
from typing import Any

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


def run_one(
    scenario: str,
    overrides: dict[str, Any],
    seed: int,
    run_dir: str | None = None,
) -> dict[str, Any]:
    """Simulate one run and return its record; a run that fails returns its error instead
    of raising, so that one bad run does not stop the sweep.

    Args:
        scenario: a built-in name or a scenario file's path (on this worker).
        overrides: ``{"section.key": value}``: the sweep's ``--set`` and the cell's values.
        seed: the run's seed.
        run_dir: write the run folder there (``--keep-runs``; replacing a run folder left
            by an interrupted sweep, never a folder with other files in it).

    Returns:
        ``{"status": "ok" | "error", "error": str | None, "metrics": {...},
        "elapsed_s": float}``.
    """
    from swarmband.workflow import simulate

    t0 = time.perf_counter()
    try:
        result = simulate(scenario, overrides=overrides, seed=seed)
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


def snapshot_png(scenario: str, overrides: dict[str, Any], seed: int, title: str) -> bytes:
    """Run one seed again and draw its snapshots (:func:`swarmband.plot.snapshots_figure`)
    as PNG bytes, titled ``title``."""
    import io

    from swarmband.plot import snapshots_figure
    from swarmband.workflow import simulate

    result = simulate(scenario, overrides=overrides, seed=seed)
    fig = snapshots_figure(result.trajectory)
    fig.suptitle(title, fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)  # as the run folders' figures
    return buf.getvalue()

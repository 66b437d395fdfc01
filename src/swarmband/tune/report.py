"""What a study folder shows: ``trials.parquet``, ``best.toml``, ``summary.md``, ``figures/``.

Written from the study's journal at the end of every call (and on a stop), each file
replaced whole (written aside, then renamed), so that a reader never sees half a file.
"""

from __future__ import annotations

import io
import math
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmband.sweep.spec import seeds_text, value_text
from swarmband.sweep.store import write_atomic
from swarmband.tune.space import TuneSpec

if TYPE_CHECKING:
    import pandas as pd

TRIALS_FILE = "trials.parquet"
BEST_FILE = "best.toml"
SUMMARY_MD = "summary.md"
FIGURES = "figures"
#: The figures (Optuna's Matplotlib plots), by file name.
FIGURE_FILES = ("history.png", "importances.png", "slices.png")
DPI = 120
#: Rows of the summary's table of the best trials.
TOP = 10


def state_of(trial: Any) -> str:
    """``complete``, ``failed`` (with its error), ``interrupted`` (runs again), ``waiting``
    (queued to run again) or ``running``."""
    name = trial.state.name
    if name == "FAIL":
        return "failed" if "error" in trial.user_attrs else "interrupted"
    return {"COMPLETE": "complete", "WAITING": "waiting", "RUNNING": "running"}.get(
        name, name.lower()
    )


def trials_frame(study: Any, spec: TuneSpec) -> pd.DataFrame:
    """One row per trial: ``trial``, ``state``, ``value`` (the objective), ``feasible``
    (every seed meets every goal), each parameter (its key), each metric's mean over the
    seeds (its name), ``error``, ``elapsed_s`` (the runs' seconds, summed)."""
    import pandas as pd

    from swarmband import metrics

    rows = []
    for t in study.get_trials(deepcopy=False):
        state = state_of(t)
        if state == "waiting":
            continue
        a = t.user_attrs
        means = a.get("metrics", {})
        row: dict[str, Any] = {
            "trial": t.number, "state": state,
            "value": math.nan if t.value is None else float(t.value),
            "feasible": bool(a.get("feasible", False)),
        }  # fmt: skip
        for p in spec.params:
            row[p.key] = t.params.get(p.key)
        for m in metrics.METRIC_NAMES:
            v = means.get(m)
            row[m] = math.nan if v is None else float(v)
        row["error"] = a.get("error")
        row["elapsed_s"] = float(a.get("elapsed_s", math.nan))
        rows.append(row)
    columns = ["trial", "state", "value", "feasible", *[p.key for p in spec.params],
               *metrics.METRIC_NAMES, "error", "elapsed_s"]  # fmt: skip
    df = pd.DataFrame(rows, columns=columns)
    for p in spec.params:  # one type per column (parquet), whatever the choices' types
        if p.kind == "categorical" and len({type(c) for c in p.choices}) > 1:
            df[p.key] = df[p.key].map(lambda v: None if v is None else value_text(v))
    return df


def _values_text(values: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {_num(v)}" for k, v in values.items())


def _num(v: Any) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return value_text(v)


def best_toml(spec: TuneSpec, best: Any, scenario: str) -> str:
    """``best.toml``: the winning trial's whole scenario (runnable as it is), its values and
    what they achieved in comments above."""
    goals = ", ".join(g.expr for g in spec.goals)
    met = f", every goal met in every seed ({goals})" if goals else ""
    head = [
        f"# The best trial of swarmband tune on {Path(spec.scenario).name}: trial {best.number},",
        f"# mean {spec.objective.metric} = {best.value:.6g} over seeds "
        f"{seeds_text(spec.seeds)}{met}.",
        f"# Its values: {_values_text(dict(best.params))}.",
        "# The whole scenario follows (every key resolved); swarmband run best.toml runs it.",
        "",
    ]
    return "\n".join(head) + scenario


def summary_markdown(spec: TuneSpec, df: pd.DataFrame, best: Any, target: int,
                     out: Path, figures: list[str]) -> str:  # fmt: skip
    """``summary.md``: what the study searched, what it found, the best trials, the failures."""
    counts = df["state"].value_counts().to_dict() if len(df) else {}
    finished = counts.get("complete", 0) + counts.get("failed", 0)
    goals = ", ".join(f"`{g.expr}`" for g in spec.goals) or "none"
    lines = [
        f"# swarmband tune: {Path(spec.scenario).name}",
        "",
        f"- Objective: {spec.objective.direction} the mean of `{spec.objective.metric}` over "
        f"seeds {seeds_text(spec.seeds)} ({len(spec.seeds)} runs a trial).",
        f"- Goals (every seed of a winning trial meets them): {goals}.",
        "- Parameters: " + ", ".join(f"`{p.text}`" for p in spec.params) + ".",
        "- Set in every trial: " + (", ".join(f"`{k}={value_text(v)}`"
                                              for k, v in spec.overrides.items()) or "nothing")
        + ".",
        f"- Sampler: {spec.sampler}, seed {spec.seed}.",
        f"- Trials: {finished} of {target} finished ({counts.get('complete', 0)} complete, "
        f"{counts.get('failed', 0)} failed), {counts.get('interrupted', 0)} interrupted (run "
        "again).",
        "",
    ]  # fmt: skip
    if best is None:
        why = "no trial met every goal" if counts.get("complete", 0) else "no trial completed"
        lines += [f"**No best values**: {why}.", ""]
    else:
        lines += [
            f"## Best: trial {best.number}", "",
            f"Mean `{spec.objective.metric}` = {best.value:.6g}; its values:", "",
            *[f"- `{k}` = {_num(v)}" for k, v in best.params.items()], "",
            f"`{BEST_FILE}` holds its whole scenario. To check it on seeds the study never "
            "saw:", "",
            "```",
            f"swarmband sweep {out / BEST_FILE} --out {out}-check --seeds 100-119"
            + "".join(f' --goal "{g.expr}"' for g in spec.goals),
            "```", "",
        ]  # fmt: skip
    ok = df[df["state"] == "complete"] if len(df) else df
    if len(ok):
        asc = spec.objective.direction == "minimize"
        top = ok.sort_values(["feasible", "value"], ascending=[False, asc]).head(TOP)
        metric_cols = list(dict.fromkeys([spec.objective.metric, *[g.metric for g in spec.goals]]))
        head = ["trial", *[p.key for p in spec.params], *metric_cols, "goals met"]
        lines += [f"## The best {len(top)} complete trials", "",
                  "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]  # fmt: skip
        for _, r in top.iterrows():
            met = "yes" if r["feasible"] else "no"
            cells = [str(r["trial"]), *[_num(r[p.key]) for p in spec.params],
                     *[_num(r[m]) for m in metric_cols], met]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    failed = df[df["state"] == "failed"] if len(df) else df
    if len(failed):
        lines += [f"## Failed trials ({len(failed)})", ""]
        for _, r in failed.head(TOP).iterrows():
            lines.append(f"- trial {r['trial']}: {r['error']}")
        lines.append("")
    if figures:
        lines += ["## Figures", "", *[f"- `figures/{f}`" for f in figures], ""]
    return "\n".join(lines)


def draw_figures(study: Any, out: Path) -> tuple[list[str], list[str]]:
    """Optuna's Matplotlib plots of the study into ``out/figures``: the optimisation history,
    the parameters' importances and their slices; (drawn, notes on those not drawn)."""
    import matplotlib.pyplot as plt
    import optuna.visualization.matplotlib as vm

    complete = [t for t in study.get_trials(deepcopy=False) if t.state.name == "COMPLETE"]
    if len(complete) < 2:
        return [], [f"figures: not drawn: {len(complete)} complete trials (2 needed)"]
    (out / FIGURES).mkdir(exist_ok=True)
    drawn, notes = [], []
    kinds: tuple[Any, ...] = (vm.plot_optimization_history, vm.plot_param_importances,
                              vm.plot_slice)  # fmt: skip
    plots = dict(zip(FIGURE_FILES, kinds, strict=True))
    for name, plot in plots.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Optuna marks its Matplotlib plots experimental
            try:
                ax = plot(study)
            except (ValueError, RuntimeError, ZeroDivisionError) as e:
                notes.append(f"figures/{name}: not drawn ({' '.join(str(e).split())})")
                continue
        first = ax.flat[0] if hasattr(ax, "flat") else ax
        fig = first.figure
        fig.set_size_inches(max(6.4, fig.get_figwidth()), max(4.0, fig.get_figheight()))
        png = io.BytesIO()
        fig.savefig(png, format="png", dpi=DPI, bbox_inches="tight")
        plt.close(fig)
        write_atomic(out / FIGURES / name, png.getvalue())
        drawn.append(name)
    return drawn, notes


def write_outputs(
    out: Path, study: Any, spec: TuneSpec, best: Any, best_scenario: str | None, *,
    figures: bool, target: int,
) -> pd.DataFrame:  # fmt: skip
    """Write ``trials.parquet``, ``best.toml`` (when a trial wins), ``summary.md`` and
    (``figures``) ``figures/``; returns the trials' DataFrame with ``attrs["notes"]`` (what
    was not drawn and why) and ``attrs["figures"]``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    df = trials_frame(study, spec)
    buf = pa.BufferOutputStream()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), buf)
    write_atomic(out / TRIALS_FILE, buf.getvalue().to_pybytes())
    if best is not None and best_scenario is not None:
        write_atomic(out / BEST_FILE, best_toml(spec, best, best_scenario).encode())
    drawn, notes = draw_figures(study, out) if figures else ([], [])
    text = summary_markdown(spec, df, best, target, out, drawn)
    if notes:
        text += "\n" + "\n".join(f"- {n}" for n in notes) + "\n"
    write_atomic(out / SUMMARY_MD, text.encode())
    df.attrs["notes"] = notes
    df.attrs["figures"] = [str(out / FIGURES / f) for f in drawn]
    return df

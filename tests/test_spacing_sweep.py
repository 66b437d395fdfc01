"""The even-spacing goal table, reduced: a few of ``benchmarks/spacing.py``'s own cells, two
seeds each, through ``run_sweep`` with the table's goals. It checks the goals' direction (the
even mode meets them where the paper's field does not), not the full figures."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import pytest

from swarmband.sweep import run_sweep

ROOT = Path(__file__).resolve().parents[1]


def _table() -> ModuleType:
    path = ROOT / "benchmarks" / "spacing.py"
    spec = importlib.util.spec_from_file_location("spacing_table", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


TABLE = _table()
SWEEPS = {s.key: s for row in TABLE.rows() for s in row.sweeps}


def test_the_table_has_every_case_of_the_goals() -> None:
    keys = set(SWEEPS)
    for vehicle in ("holonomic", "unicycle", "ackermann"):
        for g in (1, 0.3, 0.5, 0.8):
            for n in (5, 10, 25, 50):
                assert f"ring-n{n}-g{g:g}-{vehicle}" in keys
    for vehicle in ("holonomic", "unicycle"):
        assert {f"ring-n{n}-g0.3-{vehicle}" for n in (100, 200)} <= keys
    assert {"influx", "outflux", "convoy", "arc"} <= keys
    seeds = {k: s.seeds for k, s in SWEEPS.items()}
    assert seeds["ring-n25-g0.5-holonomic"] == 100 and seeds["ring-n25-g0.5-unicycle"] == 20
    assert seeds["ring-n200-g1-holonomic"] == 20 and seeds["arc"] == 100


def _holds(out: Path) -> dict[str, bool | None]:
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    out_goals: dict[str, bool | None] = {}
    for cell in summary["cells"]:
        for goal, res in cell["goals"].items():
            prev = out_goals.get(goal, True)
            out_goals[goal] = None if res["holds"] is None else bool(prev and res["holds"])
    return out_goals


@pytest.mark.parametrize("key", ["ring-n10-g0.5-holonomic", "arc"])
def test_reduced_cells_meet_their_goals_in_the_even_mode(key: str, tmp_path: Path) -> None:
    s = SWEEPS[key]
    grid = {k: v[:1] for k, v in s.grid.items()}
    run_sweep(s.scenario, tmp_path / key, grid=grid, seeds="0-1", overrides=s.overrides,
              goals=s.goals, workers=1, figures=False)  # fmt: skip
    holds = _holds(tmp_path / key)
    assert holds == {g: True for g in s.goals}, holds


def test_the_papers_field_misses_the_spacing_goal_on_the_same_cell(tmp_path: Path) -> None:
    s = SWEEPS["ring-n25-g1-unicycle"]
    run_sweep(s.scenario, tmp_path / "paper", seeds="0-1",
              overrides={**s.overrides, "formation.spacing": "paper"}, goals=s.goals,
              workers=1, figures=False)  # fmt: skip
    holds = _holds(tmp_path / "paper")
    assert holds["spacing_cv<=0.05"] is False

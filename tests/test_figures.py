"""scripts/figures.py: the paper's result figures, each from a built-in scenario."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from swarmband import scenarios as S

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "figures.py"


def _module():
    spec = importlib.util.spec_from_file_location("figures_script", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def test_every_result_figure_of_the_paper_has_a_scenario_and_a_file():
    figures = _module().FIGURES
    numbers = {f.number for f in figures}
    assert numbers == {"4-5", "4-8", "9", "10", "11", "12", "13", "14", "15", "17", "18", "19"}
    assert set(f.scenario for f in figures) <= set(S.builtin_names())
    assert len({f.file for f in figures}) == len(figures)


def test_the_script_draws_the_chosen_figures_titled_and_indexed(tmp_path):
    mod = _module()
    assert mod.main(["--out", str(tmp_path), "--only", "4-8,9"]) == 0
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["fig04-08-fields.png", "fig09-skinny-ellipse.png", "index.md"]
    assert all((tmp_path / f).stat().st_size > 10_000 for f in files if f.endswith(".png"))
    index = (tmp_path / "index.md").read_text(encoding="utf-8")
    assert "| Fig. 9 | Skinny ellipse with swarm members trapped inside |" in index
    assert "| Fig. 14 |" in index  # every figure indexed, drawn this time or not

"""``python -m swarmband.sim.warm``: every kernel variant compiled once, shared over processes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from swarmband.sim.warm import TASKS, shares


@pytest.mark.parametrize("jobs", [1, 2, 3, 50])
def test_shares_deal_every_task_once_and_balance_the_load(jobs: int) -> None:
    dealt = shares(jobs)
    names = [n for s in dealt for n in s]
    assert sorted(names) == sorted(TASKS) and len(dealt) == min(jobs, len(TASKS))
    loads = [sum(TASKS[n][0] for n in s) for s in dealt]
    assert max(loads) - min(loads) <= max(cost for cost, _ in TASKS.values())


def test_one_task_runs_and_an_unknown_one_is_refused() -> None:
    ok = subprocess.run([sys.executable, "-m", "swarmband.sim.warm", "--only", "table"],
                        capture_output=True, text=True, timeout=600)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run([sys.executable, "-m", "swarmband.sim.warm", "--only", "tabel"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "unknown task(s) tabel" in bad.stderr
    assert "Traceback" not in bad.stderr

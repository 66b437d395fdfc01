"""``swarmband swarm`` / ``agent`` / ``center`` as a user meets them: what the runtime cannot
run is refused before anything starts, and the help reads at 80 and 100 columns."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest


def _swarmband(*args: str, cwd: Path | None = None, columns: int | None = None) -> Any:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if columns is not None:
        env.update(COLUMNS=str(columns), TERM="dumb")
    return subprocess.run(
        [sys.executable, "-m", "swarmband", *args],
        capture_output=True, text=True, timeout=60, cwd=cwd, env=env,
    )  # fmt: skip


def test_a_convoy_is_refused_before_anything_starts(tmp_path: Path) -> None:
    p = _swarmband("swarm", "paper-convoy", "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr  # no banner before it
    assert lines[0].startswith("swarmband: error: ") and "convoy" in lines[0]
    assert p.stdout == "" and list(tmp_path.iterdir()) == []


#: Help texts that must each read on one line of the help (not broken into a narrow column).
_WHOLE = {
    "swarm": ["SIGKILL a share of the agents: 30%@60.", "Cut robots off for a while: 0-4@30-50.",
              "Override a scenario key: sim.duration=60.", "Draw the figures."],
    "agent": ["A Zenoh endpoint to reach the swarm:", "Override a scenario key (repeatable).",
              "Scenario seconds per wall second."],
    "center": ["Override a scenario key (repeatable).", "Scenario seconds per wall second."],
}  # fmt: skip


@pytest.mark.parametrize("columns", [80, 100])
@pytest.mark.parametrize("command", sorted(_WHOLE))
def test_the_help_reads_at_80_and_100_columns(command: str, columns: int) -> None:
    p = _swarmband(command, "--help", columns=columns)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert max(len(line) for line in lines) <= columns
    for text in _WHOLE[command]:
        assert any(text in line for line in lines), (text, p.stdout)
    # Every option names what it takes (no Python type names such as <list[str]>).
    assert "list[" not in p.stdout and "<float>" not in p.stdout, p.stdout

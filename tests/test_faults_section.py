"""The scenario file's ``[faults]``: validated like every key, carried out by ``swarmband swarm``
only (the launcher merges it with the command line's), and named by ``swarmband run``'s
warning."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from swarmband.runtime.faults import Faults, Kill
from swarmband.runtime.launch import with_scenario_faults
from swarmband.scenarios import ScenarioError
from swarmband.workflow import prepare

BASE = """name = "faulty"
[swarm]
n_robots = 6
[formation]
shape = "circle"
R_star = 8.0
dR_in = 1.0
dR_out = 1.0
dR_avoid = 2.0
[sim]
duration = 1.0
[faults]
"""


def scenario(tmp_path: Path, faults: str) -> Path:
    p = tmp_path / "faulty.toml"
    p.write_text(BASE + faults, encoding="utf-8")
    return p


def test_the_section_is_parsed_and_merged_with_the_command_lines(tmp_path: Path) -> None:
    p = scenario(tmp_path, 'kill = ["50%@10"]\npartition = ["0-2@3-4"]\nattack = ["10@2"]\n')
    plan = prepare(str(p))
    f = with_scenario_faults(Faults(kills=(Kill(0.2, 1.0),), loss=0.1), plan)
    assert [(k.fraction, k.time) for k in f.kills] == [(0.5, 10.0), (0.2, 1.0)]
    assert [(sorted(q.group), q.start, q.end) for q in f.partitions] == [([0, 1, 2], 3.0, 4.0)]
    assert [(a.count, a.time) for a in f.attacks] == [(10, 2.0)]
    assert f.loss == 0.1  # the command line's own settings stay


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ('kill = ["130%@5"]', "faults.kill.0", "(0, 100] %"),
        ('kill = ["30%5"]', "faults.kill.0", "PERCENT%@TIME"),
        ('attack = ["0@5"]', "faults.attack.0", "COUNT@TIME"),
        ('partition = ["0-9@1-2"]', "faults.partition.0", "0..5"),
        ('partition = ["0-2@5-1"]', "faults.partition.0", "after the start"),
        ("bogus = 1", "faults.bogus", "unknown key"),
    ],
)
def test_a_bad_fault_names_its_key(tmp_path: Path, text: str, key: str, words: str) -> None:
    p = scenario(tmp_path, text + "\n")
    with pytest.raises(ScenarioError) as e:
        prepare(str(p))
    msg = str(e.value)
    assert f": {key}: " in msg and words in msg and "\n" not in msg


def test_the_simulator_warns_that_it_does_not_inject_them(tmp_path: Path) -> None:
    p = scenario(tmp_path, 'kill = ["50%@0.5"]\n')
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "swarmband", "run", str(p), "--out", str(out), "-q",
         "--no-figures"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "faults: applies to 'swarmband swarm' only" in r.stderr
    assert (out / "metrics.json").is_file()

"""``swarmband agent --adapter``: a vehicle of the user's own, loaded, checked and driven."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from tests.test_runtime import needs_zenoh

from swarmband.errors import InvalidInput
from swarmband.runtime.adapter import Pose, VehicleAdapter, load_adapter
from swarmband.workflow import prepare

ROVER = textwrap.dedent(
    '''
    import json
    import math

    from swarmband.runtime.adapter import Pose, desired_velocity


    class Rover:
        """A holonomic rover that logs every command it is given."""

        def __init__(self, spec, robot):
            self.x, self.y = 40.0, 0.0  # outside paper-circle's band (R* = 12 m)
            self.gain, self.vmax = 2.0, 2.0
            self.path = f"commands-{robot}.jsonl"

        def pose(self):
            return Pose(self.x, self.y, 0.0, 0.0)

        def command(self, u, dt):
            vx, vy = desired_velocity(u, self.gain, self.vmax)
            self.x, self.y = self.x + vx * dt, self.y + vy * dt
            with open(self.path, "a") as log:
                log.write(json.dumps([float(u[0]), float(u[1]), dt, self.x, self.y]) + "\\n")


    def no_methods(spec, robot):
        return object()


    def broken(spec, robot):
        raise OSError("no such serial port: /dev/ttyUSB9")


    class BadPose(Rover):
        def pose(self):
            return (self.x, self.y, 0.0, 0.0)


    class NanPose(Rover):
        def pose(self):
            return Pose(math.nan, 0.0, 0.0, 0.0)
    '''
)


@pytest.fixture
def rover(tmp_path: Path) -> Path:
    path = tmp_path / "rover.py"
    path.write_text(ROVER, encoding="utf-8")
    return path


def test_an_adapter_from_a_file_is_made_for_its_robot(
    rover: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(rover.parent)
    spec = prepare("paper-circle").spec
    v = load_adapter(f"{rover}:Rover", spec, 3)
    assert isinstance(v, VehicleAdapter) and v.pose() == Pose(40.0, 0.0, 0.0, 0.0)
    v.command(np.array([-1.0, 0.0]), 0.5)
    assert v.pose().x == pytest.approx(39.0)
    assert (rover.parent / "commands-3.jsonl").is_file()


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("Rover", "must be MODULE:NAME or FILE.py:NAME"),  # (no colon: see below)
        ("Missing", "has no class or function Missing"),
        ("no_methods", "returned object, which lacks pose() and command(u, dt)"),
        ("broken", "broken failed: OSError: no such serial port: /dev/ttyUSB9"),
        ("BadPose", "pose() returned tuple, must be a swarmband.runtime.adapter.Pose"),
        ("NanPose", "the first pose() is not finite"),
    ],
)
def test_a_bad_adapter_is_one_line_naming_the_flag(
    rover: Path, monkeypatch: pytest.MonkeyPatch, name: str, text: str
) -> None:
    monkeypatch.chdir(rover.parent)
    target = str(rover) if name == "Rover" else f"{rover}:{name}"
    with pytest.raises(InvalidInput) as err:
        load_adapter(target, prepare("paper-circle").spec, 0)
    msg = str(err.value)
    assert msg.startswith("--adapter ") and text in msg and "\n" not in msg, msg


def test_a_module_that_does_not_import_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "typo.py").write_text("import nosuchpackage_xyz\n", encoding="utf-8")
    for target, text in (
        (f"{tmp_path / 'typo.py'}:Rover", "No module named 'nosuchpackage_xyz'"),
        ("nosuchmodule_xyz:Rover", "importing nosuchmodule_xyz failed: ModuleNotFoundError"),
        (f"{tmp_path / 'absent.py'}:Rover", "no file"),
    ):
        with pytest.raises(InvalidInput, match=r"^--adapter ") as err:
            load_adapter(target, prepare("paper-circle").spec, 0)
        assert text in str(err.value)


def _env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "MPLBACKEND": "Agg", "SWARMBAND_SWARM_KEY": "ab" * 32}


@needs_zenoh
def test_the_agent_drives_the_users_vehicle_toward_the_band(rover: Path) -> None:
    """One agent on loopback, alone (no centre publisher: it steers to where the path
    starts), with the adapter found as a module in the current folder: every command goes to
    the rover, and the rover, 40 m out, is driven in toward the ring of R* = 12 m."""
    cmd = [sys.executable, "-m", "swarmband", "agent", "paper-circle", "--robot", "2",
           "--adapter", "rover:Rover", "--set", "sim.duration=6", "--time-scale", "4"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=rover.parent,
                       env=_env(rover.parent))  # fmt: skip
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout.strip().splitlines()[-1])["robot"] == 2
    log = (rover.parent / "commands-2.jsonl").read_text(encoding="utf-8")
    rows = [json.loads(line) for line in log.splitlines()]
    assert len(rows) >= 10
    u = np.array([r[:2] for r in rows])
    assert np.all(np.isfinite(u)) and np.all(u[:, 0] < 0)  # toward the centre, from +x
    assert 12.0 < rows[-1][3] < 40.0 - 5.0  # it came in


@needs_zenoh
def test_a_bad_adapter_on_the_command_line_is_exit_2(rover: Path) -> None:
    cmd = [sys.executable, "-m", "swarmband", "agent", "paper-circle", "--robot", "0",
           "--adapter", "rover:broken"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=rover.parent,
                       env=_env(rover.parent))  # fmt: skip
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("swarmband: error: ") and "--adapter" in lines[0]
    cmd[5:7] = ["--robot", "10"]  # paper-circle has robots 0-9
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=rover.parent,
                       env=_env(rover.parent))  # fmt: skip
    assert p.returncode == 2 and "--robot 10" in p.stderr, p.stderr

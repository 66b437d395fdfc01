"""The readings of the ambiguous printed equations, selectable (``[formation] reading``):
S_avoid (25) by distance, with the printed square root, or uncentred as (27) is solved; gamma
as Table I's B / A, as (4)/(15)/(16) print it, or as (1) does."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import swarmband as sb
from swarmband.fields import elliptic_distance, s_avoid
from swarmband.formations import Formation
from swarmband.workflow import prepare

TOML = """name = "reading"
[swarm]
n_robots = 6
sensing_radius = 50.0
[formation]
shape = "ellipse"
R_star = 24.0
gamma = 0.5
dR_avoid = 4.4
reading = {{ {reading} }}
[sim]
duration = 6.0
seed = 3
"""


def scenario(tmp_path: Path, reading: str) -> str:
    p = tmp_path / "reading.toml"
    p.write_text(TOML.format(reading=reading), encoding="utf-8")
    return str(p)


def test_sqrt_reading_is_half_strength_at_dR_avoid_squared_and_decreasing() -> None:
    alpha, dR, kappa = 1.57, 2.0, 1.0
    assert s_avoid(dR**2, alpha, dR, kappa, sqrt=True) == pytest.approx(0.5)
    assert s_avoid(dR, alpha, dR, kappa) == pytest.approx(0.5)
    r = np.linspace(0.0, 30.0, 301)
    w = s_avoid(r, alpha, dR, kappa, sqrt=True)
    assert np.all(np.diff(w) < 0) and w[0] == pytest.approx(kappa / (1 + math.exp(-alpha * dR)))


def test_uncentred_reading_gives_epsilon_at_dR_avoid_as_27_is_solved() -> None:
    f = Formation(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4, avoid="uncentred")
    fp = f.field_params()
    assert fp.dR_avoid == 0.0 and fp.alpha_avoid == f.alpha_avoid  # (27)'s slope, centre 0
    w = s_avoid(np.array([0.0, f.dR_avoid]), fp.alpha_avoid, fp.dR_avoid, fp.kappa)
    assert w[0] == pytest.approx(f.kappa / 2)  # half strength at contact
    assert w[1] == pytest.approx(f.epsilon)  # S_avoid(dR_avoid) = eps, (27)'s own claim
    d = f.replace(avoid="distance").field_params()
    assert s_avoid(f.dR_avoid, d.alpha_avoid, d.dR_avoid, d.kappa) == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("reading", "B"), [("ratio", 12.0), ("printed", 48.0), ("surface", 24.0 / math.sqrt(0.5))]
)
def test_gamma_readings_give_the_three_printed_ellipses(
    tmp_path: Path, reading: str, B: float
) -> None:
    spec = prepare(scenario(tmp_path, f'gamma = "{reading}"')).spec
    f = spec.plan.base
    assert f.semi_axes == pytest.approx((24.0, B))
    # The point the paper's equation puts on the R* ellipse is on it (E1: (0, 12), (0, 48),
    # (0, 33.9) for Table II).
    assert elliptic_distance(np.array([[0.0, B]]), f.gamma)[0] == pytest.approx(24.0)


def test_a_stages_gamma_is_read_as_the_formations(tmp_path: Path) -> None:
    text = TOML.format(reading='gamma = "printed"') + (
        "[[formation.stages]]\nn_robots = 6\ngamma = 0.25\n"
    )
    p = tmp_path / "staged.toml"
    p.write_text(text, encoding="utf-8")
    spec = prepare(str(p)).spec
    assert spec.plan.stages[6]["gamma"] == pytest.approx(4.0)


@pytest.mark.parametrize(
    "extra",
    ["[[formation.stages]]\nn_robots = 3\ngamma = 2.0\n",
     '[[events]]\nkind = "set"\ntime = 1.0\nvalues = { gamma = 2.0 }\n'],
)  # fmt: skip
def test_a_stage_or_event_is_validated_with_its_gamma_read(tmp_path: Path, extra: str) -> None:
    """Checked as the run will use it: printed gamma 2 is B / A = 0.5, not a circle's 1."""
    base = TOML.format(reading='gamma = "printed"').replace('shape = "ellipse"', 'shape = "circle"')
    p = tmp_path / "circle.toml"
    p.write_text(base.replace("gamma = 0.5\n", "gamma = 1.0\n") + extra, encoding="utf-8")
    with pytest.raises(ValueError, match=r"gamma = 0\.5 is not allowed for a circle"):
        prepare(str(p))


def test_the_library_and_the_simulator_use_the_reading(tmp_path: Path) -> None:
    f = Formation(R_star=12.0, dR_in=2.0, dR_out=2.0, dR_avoid=3.0)
    p, nb = np.array([10.0, 0.0]), np.array([[13.0, 0.0]])
    v_dist = sb.robot_velocity(p, nb, f.replace(avoid="distance"))
    v_sqrt = sb.robot_velocity(p, nb, f.replace(avoid="sqrt"))
    # 3 m away: by distance half strength; with the square root sqrt(3) < 3, stronger.
    assert v_sqrt[0] < v_dist[0] < 0
    base = sb.robot_velocity(p, np.zeros((0, 2)), f)
    expect = s_avoid(3.0, f.alpha_avoid, 3.0, 1.0, sqrt=True)
    assert v_sqrt[0] - base[0] == pytest.approx(-expect)
    runs = {r: sb.simulate(scenario(tmp_path, f'avoid = "{r}"')) for r in ("distance", "sqrt")}
    a, b = (runs[r].trajectory.pos[-1] for r in ("distance", "sqrt"))
    assert not np.allclose(a, b)  # the reading reaches the engine


def test_sqrt_refuses_the_compiled_kernels_in_one_line(tmp_path: Path) -> None:
    path = scenario(tmp_path, 'avoid = "sqrt"')
    r = subprocess.run(
        [sys.executable, "-m", "swarmband", "run", path, "--out", str(tmp_path / "o"),
         "--set", "sim.kernel=\"numba\""],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "reading.avoid = 'sqrt'" in lines[0] and "numpy" in lines[0]


def test_an_unknown_reading_names_its_key(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"formation\.reading\.avoid"):
        prepare(scenario(tmp_path, 'avoid = "cubic"'))

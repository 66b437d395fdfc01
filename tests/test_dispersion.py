"""Section V-A's rule for N_perp (on "until the robots are equally dispersed"), as
``perp_until = "dispersed"``: the test itself, the engine's switch, and where it is refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

import swarmband as sb
from swarmband.fields import ellipse_arc_length, ellipse_perimeter_exact
from swarmband.formations import Formation
from swarmband.scenarios import ScenarioError, departures, load
from swarmband.sim.dispersion import DISPERSED_CV, equally_dispersed

ELLIPSE = Formation(R_star=24.0, gamma=0.5, dR_in=2.0, dR_out=2.0, dR_avoid=4.4)


def _on_ellipse(f: Formation, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along f's R* ellipse (formation frame = world here)."""
    a, b = f.R_star, f.gamma * f.R_star
    theta = np.linspace(0.0, 2.0 * np.pi, 20001)
    arc = ellipse_arc_length(theta, a, b)
    t = np.interp(s, arc, theta)
    return np.column_stack([a * np.cos(t), b * np.sin(t)])


def test_even_robots_in_the_band_are_dispersed_bunched_or_outside_ones_not() -> None:
    P = ellipse_perimeter_exact(24.0, 12.0)
    even = _on_ellipse(ELLIPSE, np.arange(10) * P / 10 + 1.0)
    assert equally_dispersed(even, ELLIPSE, (0.0, 0.0), 0.0)
    # Moved and turned with the formation: the same.
    c, h = np.array([5.0, -3.0]), 0.7
    rot = np.array([[math.cos(h), -math.sin(h)], [math.sin(h), math.cos(h)]])
    assert equally_dispersed(even @ rot.T + c, ELLIPSE, c, h)
    bunched = _on_ellipse(ELLIPSE, np.linspace(0.0, 0.3 * P, 10))
    assert not equally_dispersed(bunched, ELLIPSE, (0.0, 0.0), 0.0)
    out = even.copy()
    out[3] *= 1.2  # beyond R_out
    assert not equally_dispersed(out, ELLIPSE, (0.0, 0.0), 0.0)
    # The threshold is the spacing_cv of the gaps.
    jitter = _on_ellipse(ELLIPSE, np.arange(10) * P / 10 + np.tile([0.0, 0.15 * P / 10], 5))
    gaps = np.tile([0.85, 1.15], 5) * P / 10
    cv = float(gaps.std() / gaps.mean())
    assert (cv > DISPERSED_CV) and not equally_dispersed(jitter, ELLIPSE, (0.0, 0.0), 0.0)
    assert equally_dispersed(jitter, ELLIPSE, (0.0, 0.0), 0.0, cv=cv + 0.01)
    assert not equally_dispersed(np.zeros((0, 2)), ELLIPSE, (0.0, 0.0), 0.0)


def test_an_arc_is_dispersed_by_the_gaps_between_its_robots() -> None:
    arc = Formation(shape="arc", R_star=100.0, gamma=1.0, dR_in=2.0, dR_out=2.0, dR_avoid=6.0)
    P = 2.0 * math.pi * 100.0
    front = _on_ellipse(arc, np.mod(np.arange(10) * 7.0 - 31.5, P))  # 7 m apart, one open side
    assert equally_dispersed(front, arc, (0.0, 0.0), 0.0)
    assert not equally_dispersed(front, ELLIPSE.replace(R_star=100.0, gamma=1.0,
                                                         dR_avoid=6.0), (0.0, 0.0), 0.0)


def test_the_engine_switches_n_perp_off_once_dispersed_and_the_ellipse_never_is() -> None:
    """Read literally, the rule fires for Table II's arc (its robots evenly apart at the
    front) and never for the ellipse: the band flow N_perp itself bunches the robots at the
    front (seed 0, by distance: spacing_cv 1.75 at the end with it on, 0.64 with the 20 s
    timer; with the printed root 0.27 and 0.12)."""
    arc = sb.simulate("paper-arc", {"formation.perp_until": "dispersed"}, seed=0)
    log = arc.trajectory.meta["log"]
    hit = [line for line in log if "equally dispersed" in line]
    assert len(hit) == 1
    t_hit = float(hit[0].split("t = ")[1].split(" s")[0])
    assert f"t = {t_hit + 0.05:.2f} s: N_perp switched off" in log
    # under the scenario's reading (the printed root) and swarmband's (by distance) alike
    ell = sb.simulate("paper-ellipse", {"formation.perp_until": "dispersed"}, seed=0)
    assert not any("N_perp" in line for line in ell.trajectory.meta["log"])
    assert ell.metrics["spacing_cv"] > 0.2 and ell.metrics["band_fraction_final"] == 1.0
    flat = sb.simulate("paper-ellipse", {"formation.perp_until": "dispersed",
                                         "formation.reading.avoid": "distance",
                                         "formation.reading.gamma": "ratio"}, seed=0)  # fmt: skip
    assert not any("N_perp" in line for line in flat.trajectory.meta["log"])
    assert flat.metrics["spacing_cv"] > 1.0 and flat.metrics["band_fraction_final"] == 1.0


def test_the_rule_is_refused_where_it_has_no_meaning() -> None:
    with pytest.raises(ScenarioError, match="perp_until = 'dispersed' is not allowed"):
        load("skinny-line", ["formation.perp_until=dispersed"])
    with pytest.raises(ScenarioError, match="perp_until = 'dispersed'"):
        load("surfaces-rings", ["formation.perp_until=dispersed"])
    from swarmband.runtime.controller import supported
    from swarmband.workflow import prepare

    with pytest.raises(ValueError, match="process runtime"):
        supported(prepare("paper-circle", {"formation.perp_until": "dispersed"}).spec)


def test_the_papers_own_rule_is_no_departure() -> None:
    sc = load("paper-circle", ["formation.perp_until=dispersed"]).scenario
    assert not any(d.startswith("formation.perp_until") for d in departures(sc))
    assert any(d.startswith("formation.perp_until = 20 s") for d in departures(
        load("paper-circle").scenario))


def test_the_rule_fires_on_the_compiled_kernels_as_on_the_reference() -> None:
    """The resident kernels keep the positions inside, where the test cannot read them: a run
    with the rule takes the copying compiled step, and switches N_perp off at the reference's
    step (paper-arc read by distance, which the kernels run)."""
    ov = {"sim.dt": 0.1, "sim.record_every": 2, "formation.reading.avoid": "distance",
          "formation.reading.gamma": "ratio"}  # fmt: skip
    logs = [sb.simulate("paper-arc", {**ov, "sim.kernel": k}).trajectory.meta["log"]
            for k in ("numpy", "numba")]  # fmt: skip
    assert logs[0] == logs[1]
    assert sum("N_perp switched off" in line for line in logs[0]) == 1

"""The formation centre over the radio (Section VI-A): received periodically, late, or lost."""

from __future__ import annotations

import numpy as np
import pytest

import swarmband as sb
from swarmband.scenarios import ScenarioError
from swarmband.sim.radio import CenterRadio


def test_each_robot_has_the_newest_broadcast_that_reached_it():
    radio = CenterRadio(3, period=1.0, latency=0.5, loss=0.0, rng=np.random.default_rng(0))
    assert np.all(radio.heard(0.4) == 0.0)
    assert np.all(radio.heard(1.4) == 0.0)  # sent at 1.0, still in the air
    assert np.all(radio.heard(1.5) == 1.0)
    assert np.all(radio.heard(3.7) == 3.0)  # sent at 3.0, in since 3.5


def test_lost_broadcasts_leave_a_robot_with_an_older_centre():
    radio = CenterRadio(2000, period=1.0, latency=0.0, loss=0.3, rng=np.random.default_rng(1))
    sent = radio.heard(10.0)
    assert sent.max() == 10.0
    assert np.mean(sent == 10.0) == pytest.approx(0.7, abs=0.04)  # this one's 30 % loss
    assert np.mean(sent == 9.0) == pytest.approx(0.3 * 0.7, abs=0.04)  # lost 10, got 9


def test_a_slow_radio_makes_the_swarm_lag_behind_a_moving_centre():
    """field-ellipse's centre moves at 0.5 m/s; heard every 10 s with 2 s latency, robots
    steer to a centre up to 12 s old: they trail it by about 0.5 m/s x (5 + 2) s more (with
    the centre-velocity term, which alone keeps them up with an exactly known centre)."""
    slow = {"comms.period": 10.0, "comms.latency": 2.0, "comms.loss": 0.0,
            "sim.duration": 200.0, "sim.dt": 0.1, "center.feedforward": True}  # fmt: skip
    exact = sb.simulate("field-ellipse", {**slow, "center.broadcast": False}, seed=0).metrics
    radio = sb.simulate("field-ellipse", slow, seed=0).metrics
    assert radio["center_lag"] > exact["center_lag"] + 2.0
    assert exact["band_fraction_final"] == 1.0


def test_the_centre_over_the_radio_is_refused_where_the_vehicles_set_it():
    with pytest.raises(ScenarioError, match=r"center\.broadcast") as err:
        sb.simulate("paper-convoy", {"center.broadcast": True, "sim.duration": 1.0})
    assert "\n" not in str(err.value)

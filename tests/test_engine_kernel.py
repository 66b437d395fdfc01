"""The engine's compiled step (swarmband.kernels) against its NumPy reference path."""

from __future__ import annotations

import numpy as np
import pytest

import swarmband
import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.sim.engine import KERNEL_MIN, Engine

# 300 robots on a 100 m circle, about 6 neighbours each within the sensing radius; 4 s (80
# steps): the robots move about 8 m (the reference's positions agree to 1e-13 m, measured).
DURATION = 4.0
DENSE = [
    "swarm.n_robots=300",
    "formation.R_star=60",
    "formation.dR_avoid=1.5",
    "swarm.sensing_radius=5",
    "init.spread=70",
    f"sim.duration={DURATION}",
    "sim.record_every=5",
]
MOVING = [
    'center.path="waypoints"',
    "center.waypoints=[[0.0, 0.0], [40.0, 10.0]]",
    "center.speed=1.5",
]


# paper-circle reads (25) with its printed square root, which runs on the NumPy reference
# only (the compiled kernels refuse it): the kernel tests take its field read by distance.
BY_DISTANCE = "formation.reading.avoid=distance"


def run(overrides: list[str]) -> sim.Trajectory:
    return swarmband.simulate("paper-circle", [BY_DISTANCE, *overrides]).trajectory


@pytest.mark.parametrize(
    "extra", [[], MOVING, ["swarm.vehicle=unicycle"]], ids=["fixed", "moving", "unicycle"]
)
def test_compiled_step_gives_the_reference_trajectory(extra: list[str]) -> None:
    """Same scenario, sim.kernel = numba vs numpy: positions agree to 1e-9 m over 4 s."""
    ref = run([*DENSE, *extra, "sim.kernel=numpy"])
    fast = run([*DENSE, *extra, "sim.kernel=numba"])
    assert ref.pos.shape == fast.pos.shape
    np.testing.assert_allclose(fast.pos, ref.pos, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.speed, ref.speed, rtol=0, atol=1e-9)
    # and the robots did move: the comparison is not between two standing swarms
    assert np.abs(ref.pos[-1] - ref.pos[0]).max() > 1.0


def spec(overrides: list[str]) -> sim.RunSpec:
    loaded = S.load("paper-circle", [BY_DISTANCE, *overrides])
    return S.build(loaded.scenario, loaded.source, loaded.base_dir)


def test_auto_takes_the_compiled_step_for_large_swarms_only() -> None:
    big = [f"swarm.n_robots={KERNEL_MIN}", "sim.duration=1", "init.spread=200"]
    assert Engine(spec(big)).compiled()
    assert not Engine(spec([f"swarm.n_robots={KERNEL_MIN - 1}", "sim.duration=1"])).compiled()
    # comms delays and Ackermann vehicles run compiled too
    assert Engine(spec([*big, "comms.period=0.5"])).compiled()
    assert Engine(spec([*big, "swarm.vehicle=ackermann"])).compiled()
    assert not Engine(spec([*big, "sim.kernel=numpy"])).compiled()


def test_record_every_zero_keeps_only_the_final_step() -> None:
    tr = run([*DENSE, "sim.record_every=0", "sim.kernel=numba"])
    ref = run([*DENSE, "sim.kernel=numba"])
    assert tr.n_steps == 1 and tr.t[0] == pytest.approx(DURATION)
    np.testing.assert_array_equal(tr.pos[0], ref.pos[-1])


def test_compiled_step_with_joining_robots_gives_the_reference_trajectory(tmp_path) -> None:
    """Robots joining at run time (and GPS noise) take the per-step compiled path."""
    text = S.builtin_text("paper-circle").replace('avoid = "sqrt"', 'avoid = "distance"') + (
        '\n[[events]]\ntime = 2.0\nkind = "join"\nrobots = [0, 1, 2, 3, 4]\n'
    )
    scn = tmp_path / "join.toml"
    scn.write_text(text, encoding="utf-8")
    out = {}
    for kernel in ("numpy", "numba"):
        loaded = S.load(str(scn), [*DENSE, f"sim.kernel={kernel}"])
        out[kernel] = sim.simulate(S.build(loaded.scenario, loaded.source, loaded.base_dir))
    ref, fast = out["numpy"], out["numba"]
    assert not ref.active[0, 0] and ref.active[-1, 0]
    np.testing.assert_array_equal(fast.active, ref.active)
    np.testing.assert_allclose(fast.pos, ref.pos, rtol=0, atol=1e-9)

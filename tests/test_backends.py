"""One engine loop over two step backends: chosen once per run, the same run on each."""

from __future__ import annotations

import numpy as np
import pytest

import swarmband as sb
import swarmband.sim as sim
from swarmband.workflow import prepare

# The built-in scenarios the compiled kernels take (holonomic or unicycle fleets, perfect
# links, no leader-follower line), shortened: the comparison is of the step, not the claim.
COMPILED_BUILTINS = ["paper-arc", "paper-circle", "paper-ellipse", "paper-ellipse-table"]
SHORT = {"sim.duration": 8.0}


def _run(name: str, **overrides: object) -> sb.RunResult:
    return sb.simulate(name, {**SHORT, **overrides})


@pytest.mark.parametrize("name", [*COMPILED_BUILTINS, "paper-convoy"])
def test_every_compiled_builtin_gives_the_reference_run(name: str) -> None:
    extra = {"sim.duration": 40.0} if name == "paper-convoy" else {}
    ref = _run(name, **{"sim.kernel": "numpy", **extra})
    fast = _run(name, **{"sim.kernel": "numba", **extra})
    np.testing.assert_allclose(fast.trajectory.pos, ref.trajectory.pos, rtol=0, atol=1e-8)
    assert np.abs(ref.trajectory.pos[-1] - ref.trajectory.pos[0]).max() > 0.5, "nobody moved"
    for k, v in ref.metrics.items():
        w = fast.metrics[k]
        assert (np.isnan(v) and np.isnan(w)) or v == pytest.approx(w, rel=1e-6, abs=1e-6), k


@pytest.mark.parametrize(
    "overrides, kind",
    [
        ({"sim.kernel": "numpy"}, sim.NumpyStep),
        ({"sim.kernel": "numba"}, sim.ResidentStep),
        ({"sim.kernel": "numba", "comms.gps_sigma": 0.1}, sim.CompiledStep),
        ({}, sim.NumpyStep),  # auto, 10 robots: the reference
    ],
)
def test_the_backend_is_chosen_once_from_the_run(overrides: dict[str, object], kind: type) -> None:
    engine = sim.Engine(prepare("paper-circle", {**SHORT, **overrides}).spec)
    assert isinstance(engine.backend(), kind)


def test_convoy_and_joins_take_the_copying_compiled_step() -> None:
    engine = sim.Engine(prepare("paper-convoy", {"sim.kernel": "numba"}).spec)
    assert isinstance(engine.backend(), sim.CompiledStep)


@pytest.mark.parametrize("search, cells", [("dense", "dense"), ("kdtree", "cells")])
def test_sim_search_reaches_the_compiled_backend(search: str, cells: str) -> None:
    over = {**SHORT, "sim.kernel": "numba", "sim.search": search}
    engine = sim.Engine(prepare("paper-circle", over).spec)
    backend = engine.backend()
    assert isinstance(backend, sim.ResidentStep) and backend.search == cells
    traj = engine.run()
    assert backend.swarm is not None and backend.swarm.search == cells
    ref = _run("paper-circle", **{"sim.kernel": "numpy", "sim.search": search})
    np.testing.assert_allclose(traj.pos, ref.trajectory.pos, rtol=0, atol=1e-8)


def test_a_step_with_formations_of_their_own_is_taken_by_the_reference() -> None:
    """Robots that know different member counts steer to different formations: the compiled
    backend hands that step to the NumPy one (the kernels take one formation per swarm)."""
    spec = prepare("paper-circle", {**SHORT, "sim.kernel": "numba", "comms.gps_sigma": 0.01}).spec
    engine = sim.Engine(spec)
    backend = engine.backend()
    assert isinstance(backend, sim.CompiledStep)
    calls: list[int] = []
    real = backend.reference.step

    def spy(state: np.ndarray, snap: sim.Snapshot) -> np.ndarray:
        calls.append(1)
        return real(state, snap)

    backend.reference.step = spy  # type: ignore[method-assign]
    tg = engine.targets(0.0, engine.state[:, :2], np.ones(10, bool), np.full(10, 10), None)
    snap = sim.Snapshot(0.0, engine.state[:, :2], np.ones(10, bool), tg, 1.0, None)
    backend.step(engine.state, snap)
    assert calls == [], "a uniform step went to the reference"
    tg.uniform = False
    backend.step(engine.state, snap)
    assert calls == [1]

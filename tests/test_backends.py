"""One engine loop over two step backends: chosen once per run, the same run on each."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import swarmband as sb
import swarmband.scenarios as S
import swarmband.sim as sim
from swarmband.errors import InvalidInput
from swarmband.scenarios.registry import describe
from swarmband.workflow import prepare

# Every built-in scenario, shortened (the comparison is of the step, not of the claim); the
# influx keeps its join (60 s) and its failures (160 s) at a coarser step. A built-in scenario
# not named here (one added later) is compared too, over SHORT: give it an entry only where 8 s
# does not reach what its step does differently.
SHORT = {"sim.duration": 8.0}
RUNS: dict[str, dict[str, object]] = {
    "paper-convoy": {"sim.duration": 40.0},
    "field-ellipse": {"sim.duration": 20.0},  # Ackermann UGVs, lossy latent links, GPS noise
    "field-line": {"sim.duration": 20.0},  # a leader-follower line
    "paper-influx": {"sim.duration": 200.0, "sim.dt": 0.2},
    # the even-spacing controller (window search, arc walls, per-robot formations)
    "even-arc": {},
    "even-circle": {},
    "even-convoy": {"sim.duration": 40.0},
    "even-influx": {"sim.duration": 200.0, "sim.dt": 0.2},
    "even-holes": {"sim.duration": 70.0, "sim.dt": 0.2},  # the failures at 60 s
    # the robots start beside the disc (its edge avoidance is NumPy in both, the rest not)
    "obstacle-pass": {"sim.duration": 20.0, "center.waypoints": [[90.0, 0.0], [240.0, 0.0]]},
}
VARIANTS: dict[str, tuple[str, dict[str, object]]] = {
    # Ackermann vehicles with perfect links; failures with perfect links (the silent members
    # are avoided where last heard until the timeout, robots know different member counts)
    "circle-ackermann": ("paper-circle", {"swarm.vehicle": "ackermann"}),
    "influx-perfect-links": (
        "paper-influx", {"sim.duration": 200.0, "sim.dt": 0.2, "comms.period": 0.0}
    ),
}


def _run(name: str, **overrides: object) -> sb.RunResult:
    return sb.simulate(name, {**SHORT, **overrides})


def _reads_sqrt(name: str) -> bool:
    """Whether a built-in reads (25) with its printed square root (Table II's scenarios),
    which runs on the NumPy reference only."""
    return S.load(name).scenario.formation.reading.avoid == "sqrt"


# paper-circle's own reading runs on NumPy only: the backend choice is tested read by distance.
BY_DISTANCE = {"formation.reading.avoid": "distance"}


BUILTINS = sorted(name for name, _ in describe())


def test_every_builtin_is_compared() -> None:
    assert set(RUNS) <= set(BUILTINS), "an entry for a scenario that is not built in"
    assert not set(VARIANTS) & set(BUILTINS)
    assert all(VARIANTS[v][0] in BUILTINS for v in VARIANTS)


@pytest.mark.parametrize("case", [*BUILTINS, *VARIANTS])
def test_every_builtin_gives_the_reference_run_on_the_compiled_backend(case: str) -> None:
    name, extra = VARIANTS.get(case, (case, RUNS.get(case, {})))
    if _reads_sqrt(name):  # refused in one line, chosen NumPy by auto; compared by distance
        with pytest.raises(InvalidInput, match="'sqrt' is not allowed with the compiled kernels"):
            _run(name, **{"sim.kernel": "numba", **extra})
        assert isinstance(sim.Engine(_run(name, **extra).spec).backend(), sim.NumpyStep)
        extra = {**extra, **BY_DISTANCE}
    ref = _run(name, **{"sim.kernel": "numpy", **extra})
    fast = _run(name, **{"sim.kernel": "numba", **extra})
    assert not isinstance(sim.Engine(fast.spec).backend(), sim.NumpyStep)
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
    engine = sim.Engine(prepare("paper-circle", {**SHORT, **BY_DISTANCE, **overrides}).spec)
    assert isinstance(engine.backend(), kind)


def test_convoy_and_joins_take_the_copying_compiled_step() -> None:
    engine = sim.Engine(prepare("paper-convoy", {"sim.kernel": "numba"}).spec)
    assert isinstance(engine.backend(), sim.CompiledStep)


@pytest.mark.parametrize("search, cells", [("dense", "dense"), ("kdtree", "cells")])
def test_sim_search_reaches_the_compiled_backend(search: str, cells: str) -> None:
    over = {**SHORT, **BY_DISTANCE, "sim.kernel": "numba", "sim.search": search}
    engine = sim.Engine(prepare("paper-circle", over).spec)
    backend = engine.backend()
    assert isinstance(backend, sim.ResidentStep) and backend.search == cells
    traj = engine.run()
    assert backend.swarm is not None and backend.swarm.search == cells
    ref = _run("paper-circle", **{**BY_DISTANCE, "sim.kernel": "numpy", "sim.search": search})
    np.testing.assert_allclose(traj.pos, ref.trajectory.pos, rtol=0, atol=1e-8)


def test_formations_of_their_own_and_silent_members_are_computed_compiled() -> None:
    """Robots that know different member counts steer to formations of their own (here with
    different dR_avoid too), two have failed and one of them is still believed alive: the
    compiled backend's commands are the reference's, without handing the step over."""
    spec = prepare("paper-influx", {"sim.kernel": "numba", "comms.period": 0.0}).spec
    engine = sim.Engine(spec)
    backend = engine.backend()
    assert isinstance(backend, sim.CompiledStep)
    rng = np.random.default_rng(3)
    pos = rng.uniform(-15.0, 15.0, (10, 2))
    pos[4] = pos[3]  # two robots at the very same point (E23)
    active = np.ones(10, dtype=bool)
    active[[2, 7]] = False
    known = np.where(np.arange(10) < 5, 5, 10)
    tg = engine.targets(100.0, pos, active, known, None)
    assert not tg.uniform
    dR = np.where(np.arange(10) < 5, 4.4, 6.0)
    tg = dataclasses.replace(tg, fp=tg.fp._replace(dR_avoid=dR))
    fresh = np.ones(10, dtype=bool)
    fresh[7] = False  # robot 2 silent but within the timeout, robot 7 given up
    last = pos.copy()
    last[2] += 1.5  # where robot 2 was last heard
    snap = sim.Snapshot(
        t=100.0, fixes=pos, active=active, targets=tg, perp=1.0, obstacles=None,
        heard=sim.Heard(positions=last, fresh=fresh),
    )  # fmt: skip
    # Neither per-robot formations nor a silent member avoided can take the fused kernels.
    assert not backend.fuses(snap)
    assert not backend.fuses(
        dataclasses.replace(snap, targets=dataclasses.replace(tg, uniform=True))
    )  # fmt: skip
    calls: list[int] = []
    real = backend.reference.commands

    def spy(s: sim.Snapshot) -> np.ndarray:
        calls.append(1)
        return real(s)

    backend.reference.commands = spy  # type: ignore[method-assign]
    fast = backend.commands(snap)
    assert calls == []
    ref = real(snap)
    np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-12)
    assert np.all(fast[~active] == 0.0)
    gone = real(dataclasses.replace(snap, heard=sim.Heard(positions=last, fresh=fresh & active)))
    assert np.abs(gone - ref).max() > 1e-3, "the silent member made no difference"


def test_a_run_on_the_reference_backend_never_imports_numba() -> None:
    """The kernels (and Numba, about a second to import) load only when a compiled backend
    is chosen: a small run, and the command line's start, do without them."""
    import subprocess
    import sys

    code = (
        "import sys, swarmband as sb\n"
        "r = sb.simulate('paper-circle', overrides={'sim.duration': 1.0, 'sim.kernel': 'numpy'})\n"
        "assert r.metrics['collisions'] == 0\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'numba'"
        " or m.startswith('swarmband.kernels')))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]", done.stdout
    code = "import sys, swarmband.cli.application\nprint('numba' in sys.modules)\n"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "False"


@pytest.mark.parametrize(("name", "search"), [("paper-circle", "dense"), ("even-circle", "kdtree")])
def test_the_command_phase_over_some_rows_is_the_whole_swarms(name: str, search: str) -> None:
    """The reference's command phase over the m rows of some robots (their ids given, as a
    robot's own process lays out the members it hears) gives what it gives those robots'
    rows of the whole swarm; the tie-break of two coincident robots (E23) takes their ids."""
    spec = prepare(name, {"sim.search": search}).spec
    n = spec.swarm.n
    rng = np.random.default_rng(4)
    state = np.zeros((n, 4))
    state[:, :2] = spec.swarm.init_pos + rng.normal(0.0, 2.0, (n, 2))
    state[:, 2] = rng.uniform(-3.0, 3.0, n)
    rows = np.array([1, 3, 4, 6, 8], dtype=np.intp)
    state[4, :2] = state[3, :2]  # two robots at the very same point
    engine, step = sim.Engine(spec), sim.NumpyStep(spec)
    every = np.ones(n, dtype=bool)
    tg = engine.targets(4.0, state[:, :2], every, np.full(n, n, dtype=np.int64), None)
    assert tg.uniform  # the same terms for every row: they serve the m rows as they are
    some = np.zeros(n, dtype=bool)
    some[rows] = True

    def snap(pos: np.ndarray, fresh: np.ndarray) -> sim.Snapshot:
        return sim.Snapshot(
            t=4.0, fixes=pos, active=fresh, targets=tg, perp=1.0, obstacles=None,
            heard=sim.Heard(positions=pos, fresh=fresh),
        )  # fmt: skip

    whole = step.commands(snap(state[:, :2], some), state)[rows]
    part = step.commands(snap(state[rows, :2], np.ones(5, dtype=bool)), state[rows], rows)
    np.testing.assert_allclose(part, whole, rtol=1e-12, atol=1e-12)
    by_row = step.commands(  # the rows' own indices as ids (one kind of vehicle: one guard)
        snap(state[rows, :2], np.ones(5, dtype=bool)), state[rows], np.arange(5)
    )
    assert np.abs(by_row - whole).max() > 1e-3, "the ids made no difference"


def test_one_neighbour_limit_for_the_reference_and_the_kernels() -> None:
    from swarmband import kernels
    from swarmband.fields.neighbours import DENSE_LIMIT
    from swarmband.sim import backends

    assert backends.DENSE_LIMIT is DENSE_LIMIT
    assert kernels.DENSE_LIMIT == DENSE_LIMIT

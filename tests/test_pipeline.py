"""One step of named phases, stages composed per run, and backends that say what they
support (chosen as the first that does, or named by the caller)."""

from __future__ import annotations

import numpy as np
import pytest

import swarmband as sb
from swarmband.errors import InvalidInput
from swarmband.sim import Engine, simulate
from swarmband.sim.backends import (
    BACKENDS,
    CompiledStep,
    NumpyStep,
    ResidentStep,
    choose_backend,
)
from swarmband.sim.stages import (
    CenterBroadcastStage,
    EvenStage,
    LeaderFollowerStage,
    SurfacesStage,
)
from swarmband.workflow import prepare

SHORT = {"sim.duration": 2.0}
# paper-circle reads (25) with its printed square root, which runs on the NumPy reference
# only (the compiled kernels refuse it): the backend tests take its field read by distance.
BY_DISTANCE = {"formation.reading.avoid": "distance"}


def _spec(name: str, **over: object) -> object:
    by = BY_DISTANCE if name == "paper-circle" else {}
    return prepare(name, {**SHORT, **by, **over}).spec


def test_each_backend_says_what_it_supports() -> None:
    circle, convoy = _spec("paper-circle"), _spec("paper-convoy")
    sqrt = _spec("paper-circle", **{"formation.reading.avoid": "sqrt"})
    assert {name: kind.supports(circle) for name, kind in BACKENDS.items()} == {
        "numpy": None, "compiled": None, "resident": None,
    }  # fmt: skip
    assert NumpyStep.supports(convoy) is None and CompiledStep.supports(convoy) is None
    why = ResidentStep.supports(convoy)
    assert why is not None and "[convoy]" in why and "\n" not in why
    assert NumpyStep.supports(sqrt) is None
    for kind in (CompiledStep, ResidentStep):
        reason = kind.supports(sqrt)
        assert reason is not None and "'sqrt'" in reason
    # Section V-A's dispersion test reads the positions each step: the copying kernels run it
    arc = _spec("paper-arc", **BY_DISTANCE)
    why = ResidentStep.supports(arc)
    assert why is not None and "perp_until = 'dispersed'" in why
    assert isinstance(choose_backend(arc, compiled=True), CompiledStep)
    gps = ResidentStep.supports(_spec("paper-circle", **{"comms.gps_sigma": 0.1}))
    assert gps is not None and "gps_sigma" in gps


def test_the_first_backend_that_supports_the_run_is_chosen() -> None:
    assert isinstance(choose_backend(_spec("paper-circle"), compiled=True), ResidentStep)
    assert isinstance(choose_backend(_spec("paper-convoy"), compiled=True), CompiledStep)
    assert isinstance(choose_backend(_spec("paper-convoy"), compiled=False), NumpyStep)
    sqrt = _spec("paper-circle", **{"formation.reading.avoid": "sqrt"})
    with pytest.raises(InvalidInput, match="'sqrt' is not allowed with the compiled kernels"):
        choose_backend(sqrt, compiled=True)


@pytest.mark.parametrize("name", ["numpy", "compiled", "resident"])
def test_a_named_backend_runs_the_run_as_chosen_ones_do(name: str) -> None:
    ref = sb.simulate("paper-circle", {**SHORT, **BY_DISTANCE, "sim.kernel": "numpy"})
    got = sb.simulate("paper-circle", {**SHORT, **BY_DISTANCE}, backend=name)
    np.testing.assert_allclose(got.trajectory.pos, ref.trajectory.pos, rtol=0, atol=1e-8)
    eng = Engine(got.spec, name)  # type: ignore[arg-type]
    assert eng.backend().name == name


def test_an_injected_backend_object_is_the_one_that_runs() -> None:
    p = prepare("paper-convoy", SHORT)
    mine = NumpyStep(p.spec)
    calls: list[float] = []
    real = mine.step

    def counted(state: np.ndarray, snap: object) -> np.ndarray:
        calls.append(1.0)
        return real(state, snap)  # type: ignore[arg-type]

    mine.step = counted  # type: ignore[method-assign]
    r = p.run(backend=mine)
    assert len(calls) == p.spec.steps
    ref = simulate(p.spec, backend="numpy")
    np.testing.assert_array_equal(r.trajectory.pos, ref.pos)


def test_a_backend_that_does_not_support_the_run_is_one_line() -> None:
    with pytest.raises(InvalidInput) as e:
        sb.simulate("paper-convoy", SHORT, backend="resident")
    msg = str(e.value)
    assert msg.startswith("backend 'resident' does not support this run: ") and "\n" not in msg
    assert "[convoy]" in msg
    spec = _spec("paper-circle", **{"formation.reading.avoid": "sqrt"})
    with pytest.raises(InvalidInput, match="backend 'compiled' does not support this run"):
        simulate(spec, backend=CompiledStep(_spec("paper-circle")))  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match="must be one of numpy, compiled, resident"):
        prepare("paper-circle", SHORT).run(backend="cuda")


@pytest.mark.parametrize(
    "name, over, stages",
    [
        ("paper-circle", {}, []),
        ("field-line", {}, [LeaderFollowerStage]),
        ("paper-circle", {"center.broadcast": True}, [CenterBroadcastStage]),
        ("surfaces-pair", {}, [SurfacesStage]),
        ("even-surfaces", {}, [SurfacesStage, EvenStage]),
        ("even-circle", {}, [EvenStage]),
    ],
)
def test_a_run_composes_the_target_stages_its_spec_needs(
    name: str, over: dict[str, object], stages: list[type]
) -> None:
    eng = Engine(_spec(name, **over))  # type: ignore[arg-type]
    assert [type(s) for s in eng.stages] == stages


@pytest.mark.parametrize(
    "name, over",
    [
        ("paper-circle", {"comms.gps_sigma": 0.2}),  # the field at the fixes
        ("paper-convoy", {}),  # the convoy's vehicles avoided
        ("paper-circle", {"swarm.vehicle": "unicycle"}),  # the whole step in the kernels
        # 140 robots: the cell list (kept in the workspace from step to step) and all pairs
        ("paper-circle", {"swarm.n_robots": 140, "init.spread": 60, "sim.search": "kdtree"}),
        ("paper-circle", {"swarm.n_robots": 140, "init.spread": 60, "sim.search": "dense"}),
        ("paper-circle", {"swarm.n_robots": 140, "init.spread": 60, "comms.gps_sigma": 0.2}),
    ],
)
def test_the_fused_compiled_step_is_the_reference_step(name: str, over: dict[str, object]) -> None:
    spec = _spec(name, **{"sim.kernel": "numba", **over})
    eng = Engine(spec, "compiled")  # type: ignore[arg-type]
    fused = eng.backend()
    assert isinstance(fused, CompiledStep)
    ref = NumpyStep(spec)
    state = eng.state.copy()
    for k in range(5):
        snap = eng.snapshot(k)
        assert snap.targets.uniform and fused.fuses(snap)
        want = ref.step(state, snap)
        got = fused.step(state, snap)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
        state = eng.state = want


def test_the_fused_step_keeps_inactive_robots_and_parts_coincident_ones() -> None:
    """Robots that have not joined yet stand (speed 0) where they are; two active robots at
    the very same point are pushed apart by the tie-break (E23), as in the reference."""
    spec = _spec("paper-influx", **{"sim.kernel": "numba", "comms.period": 0.0})
    eng = Engine(spec, "compiled")  # type: ignore[arg-type]
    fused = eng.backend()
    assert isinstance(fused, CompiledStep)
    active = spec.swarm.membership.active(0.0)
    on = np.flatnonzero(active)
    assert not active.all()
    eng.state[on[1], :2] = eng.state[on[0], :2]  # two robots at one point
    eng.state[~active, 3] = 0.5  # the membership phase stops them
    snap = eng.snapshot(0)
    state = eng.state.copy()
    assert snap.targets.uniform and np.array_equal(snap.active, active) and fused.fuses(snap)
    want = NumpyStep(spec).step(state, snap)
    got = fused.step(state, snap)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(got[~active, :3], state[~active, :3])
    assert np.all(got[~active, 3] == 0.0)
    assert np.hypot(*(got[on[1], :2] - got[on[0], :2])) > 0.0

"""Several surfaces summed, (5): the library, the scenario file, both compute paths, the
metrics, the run folder and the figures."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from tests.cli_output import one_line

import swarmband as sb
from swarmband.fields import formation_field
from swarmband.formations import Formation, Surfaces
from swarmband.io.runfolder import RunFolderError, read_run
from swarmband.metrics import all_metrics, in_band, spacing_cv, surface_metrics
from swarmband.sim import Trajectory

RINGS = "surfaces-rings"
S_BUILTIN = Path(sb.__file__).parent / "scenarios" / "builtin"
PAIR = "surfaces-pair"


def _ring(R: float, dR_avoid: float = 5.0, **kw: float | tuple[float, float]) -> Formation:
    return Formation(shape="circle", R_star=R, dR_in=1.5, dR_out=1.5, dR_avoid=dR_avoid, **kw)


# -- the library --------------------------------------------------------------------------


def test_each_robot_steers_to_its_own_surface_placed_around_the_centre() -> None:
    inner, outer = (
        _ring(10.0),
        Formation(
            R_star=20.0, gamma=0.5, dR_in=2, dR_out=2, dR_avoid=6.0, center=(0.0, 16.0), heading=0.3
        ),
    )
    sf = Surfaces.from_counts([inner, outer], [2, 3])
    assert sf.which.tolist() == [0, 0, 1, 1, 1] and sf.counts() == [2, 3]
    fp, centers, headings, line = sf.steer((5.0, -1.0), math.pi / 2)
    assert fp.R_star.tolist() == [10.0, 10.0, 20.0, 20.0, 20.0]
    assert fp.dR_avoid.tolist() == [5.0, 5.0, 6.0, 6.0, 6.0]
    assert np.allclose(fp.gamma, [1, 1, 0.5, 0.5, 0.5])
    # The offset (0, 16) along the frame's y turns with the heading: 16 m to the west.
    assert np.allclose(centers[:2], [5.0, -1.0]) and np.allclose(centers[2:], [-11.0, -1.0])
    assert np.allclose(headings, [math.pi / 2] * 2 + [math.pi / 2 + 0.3] * 3)
    assert not line.any()
    placed = sf.placed(1, (5.0, -1.0), math.pi / 2)
    assert np.allclose(placed.center, (-11.0, -1.0)) and placed.heading == pytest.approx(
        1.8708, abs=1e-4
    )


@pytest.mark.parametrize(
    ("which", "text"),
    [
        (np.array([0, 0, 2]), "must lie in 0..1"),
        (np.array([0, 0, 0]), "surfaces.1: no robot follows it"),
        (np.array([[0, 1]]), "[n] integer array"),
        (np.array([0.0, 1.0]), "[n] integer array"),
    ],
)
def test_a_bad_assignment_is_a_value_error(which: np.ndarray, text: str) -> None:
    with pytest.raises(ValueError, match=text.replace("[", r"\[").replace("]", r"\]")):
        Surfaces((_ring(10.0), _ring(20.0)), which)


def test_a_leader_follower_line_is_not_a_surface() -> None:
    lf = Formation(shape="leader_follower_line", R_star=10, dR_in=1, dR_out=1, dR_avoid=3)
    with pytest.raises(ValueError, match="leader_follower_line"):
        Surfaces.from_counts([lf], [3])


def test_the_description_reads_back() -> None:
    sf = Surfaces.from_counts([_ring(10.0), _ring(20.0, center=(1.0, 2.0))], [3, 4])
    back = Surfaces.from_json(sf.to_json())
    assert back.formations == sf.formations and back.which.tolist() == sf.which.tolist()
    with pytest.raises(ValueError, match="malformed"):
        Surfaces.from_json('{"formations": [{"R_star": -1}], "which": [0]}')


def _radial(forms: list[Formation], weights: list[float], r: np.ndarray) -> np.ndarray:
    """The summed field (5) along the +x ray, its x component (outward)."""
    p = np.stack([r, np.zeros_like(r)], axis=-1)
    v = sum(w * formation_field(p, f.center, f.heading, f.field_params(), perp=0.0)
            for f, w in zip(forms, weights, strict=True))  # fmt: skip
    return np.asarray(v)[:, 0]


def test_equal_weights_trap_robots_between_two_rings_membership_weights_on_each() -> None:
    """Why (5)'s weights are memberships: the plain sum of two rings' fields (w = 1 each)
    has its only stable zero between the bands, on neither; each ring's own field has its
    zero on its R*."""
    inner, outer = _ring(12.0), _ring(24.0)
    r = np.linspace(5.0, 35.0, 30001)
    both = _radial([inner, outer], [1.0, 1.0], r)
    # Stable zeros: the outward component goes from + to - as r grows.
    stable = r[1:][(both[:-1] > 0) & (both[1:] <= 0)]
    assert stable.size == 1
    assert inner.R_out + 1.0 < stable[0] < outer.R_in - 1.0
    assert both[np.argmin(abs(r - inner.R_star))] > 0.5  # a robot on the inner ring is pushed off
    assert both[np.argmin(abs(r - outer.R_star))] < -0.5  # and one on the outer ring pulled in
    for f in (inner, outer):
        own = _radial([f], [1.0], r)
        zero = r[1:][(own[:-1] > 0) & (own[1:] <= 0)]
        assert zero.size == 1 and abs(zero[0] - f.R_star) < 0.01


# -- the claim: every surface settles, evenly, on both compute paths ---------------------


@pytest.fixture(scope="module")
def rings() -> dict[str, sb.RunResult]:
    return {k: sb.simulate(RINGS, overrides={"sim.kernel": k}) for k in ("numpy", "numba")}


def test_two_rings_each_settle_evenly_with_their_own_robots(rings: dict[str, sb.RunResult]) -> None:
    r = rings["numpy"]
    tr = r.trajectory
    moved = np.hypot(*(tr.pos[-1] - tr.pos[0]).T)
    assert np.all(moved > 1.0)  # the robots did move
    m = r.metrics
    assert m["band_fraction_final"] == 1.0 and m["collisions"] == 0
    assert m["time_to_band_all"] <= 60.0 and m["spacing_cv"] <= 0.05
    per = surface_metrics(tr)
    assert [s["robots"] for s in per] == [list(range(8)), list(range(8, 24))]
    for s, R in zip(per, (12.0, 24.0), strict=True):
        assert s["R_star"] == R and s["metrics"]["spacing_cv"] <= 0.05
        assert s["metrics"]["band_fraction_final"] == 1.0
        radius = np.hypot(*tr.pos[-1, s["robots"]].T)
        assert np.all(abs(radius - R) <= 1.5)  # on its own ring, not the other
    assert m["spacing_cv"] == max(s["metrics"]["spacing_cv"] for s in per)


def test_the_compiled_path_runs_the_same_surfaces(rings: dict[str, sb.RunResult]) -> None:
    a, b = rings["numpy"].trajectory, rings["numba"].trajectory
    assert np.allclose(a.pos, b.pos, atol=1e-6)
    for k, v in rings["numpy"].metrics.items():
        w = rings["numba"].metrics[k]
        assert (math.isnan(v) and math.isnan(w)) or v == pytest.approx(w, abs=1e-6), k


def test_two_ellipses_move_and_turn_with_the_centre() -> None:
    r = sb.simulate(PAIR, overrides={"sim.kernel": "numba"})
    tr, m = r.trajectory, r.metrics
    assert m["band_fraction_final"] == 1.0 and m["collisions"] == 0
    assert m["spacing_cv"] <= 0.05
    # After the turn north at (60, 0), "left of travel" is the west: robots 0-5 there.
    x_end = tr.pos[-1, :, 0]
    assert np.all(x_end[:6] < 60.0 - 5.0) and np.all(x_end[6:] > 60.0 + 5.0)
    # Each robot is measured against its own ellipse: against the swarm's centre alone
    # (one formation), nobody would be in a band.
    lone = Trajectory(tr.t, tr.pos, tr.heading, tr.speed, tr.active, tr.formation,
                      tr.vehicle_radius, tr.obstacles, {})  # fmt: skip
    assert not in_band(lone)[-1].any() and in_band(tr)[-1].all()


# -- the metrics -------------------------------------------------------------------------


def _still(pos: np.ndarray, sf: Surfaces) -> Trajectory:
    """One recorded step of robots at ``pos`` around a centre at the origin."""
    n = pos.shape[0]
    form = {"xc": [0.0], "yc": [0.0], "phi": [0.0], "R_star": [10.0], "gamma": [1.0],
            "dR_in": [1.5], "dR_out": [1.5], "dR_avoid": [5.0], "n_active": [float(n)]}  # fmt: skip
    return Trajectory(
        np.zeros(1), pos[None], np.zeros((1, n)), np.zeros((1, n)), np.ones((1, n), dtype=bool),
        {k: np.asarray(v) for k, v in form.items()}, np.full(n, 0.3),
        meta={"surfaces": sf.to_json()},
    )  # fmt: skip


def test_a_robot_is_in_the_band_of_its_own_surface_only() -> None:
    sf = Surfaces.from_counts([_ring(10.0), _ring(20.0)], [4, 4])
    ang = np.linspace(0, 2 * np.pi, 4, endpoint=False)
    unit = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    right = np.concatenate([10 * unit, 20 * unit])
    swapped = np.concatenate([20 * unit, 10 * unit])
    assert all_metrics(_still(right, sf))["band_fraction_final"] == 1.0
    assert all_metrics(_still(swapped, sf))["band_fraction_final"] == 0.0
    # Even on the inner ring, bunched on the outer: the worst surface is the spacing.
    bunched = np.concatenate(
        [10 * unit, 20 * unit[[0, 0, 0, 1]] + [[0, 0], [0, 1], [0, 2], [0, 0]]]
    )
    tr = _still(bunched, sf)
    assert spacing_cv(tr.on_surface(0)) < 1e-12
    assert spacing_cv(tr) == spacing_cv(tr.on_surface(1)) > 0.5


# -- the scenario file and the command line --------------------------------------------


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "swarmband", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)  # fmt: skip


BASE = """
[swarm]
n_robots = 6
[formation]
shape = "circle"
R_star = 10.0
dR_avoid = 4.0
[sim]
duration = 2.0
"""


@pytest.mark.parametrize(
    ("surfaces", "text"),
    [
        ("[[surfaces]]\nrobots = 2\n[[surfaces]]\nrobots = 3\n",
         "surfaces: the robots add up to 5, must equal swarm.n_robots = 6"),
        ("[[surfaces]]\nrobots = 6\nradius = 3.0\n", "surfaces.0.radius: unknown key"),
        ("[[surfaces]]\nrobots = 3\n[[surfaces]]\nrobots = 3\nR_star = 1.0\n",
         "surfaces.1: dR_in = 2.0 is not allowed: must be < R_star = 1.0"),
        ("[[surfaces]]\nrobots = 6\ngamma = 0.5\n",
         "surfaces.0: gamma = 0.5 is not allowed for a circle"),
        ("[[surfaces]]\nrobots = 6\ndR_avoid = -1.0\n", "surfaces.0.dR_avoid: dR_avoid = -1.0"),
        ("[[surfaces]]\nrobots = 0\n", "surfaces.0.robots"),
        ("[[surfaces]]\nrobots = 6\noffset = [1.0, nan]\n", "surfaces.0.offset"),
        ("[[surfaces]]\nrobots = 6\nshape = \"leader_follower_line\"\n", "surfaces.0.shape"),
    ],
)  # fmt: skip
def test_bad_surface_input_is_one_line_exit_2(tmp_path: Path, surfaces: str, text: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(BASE + surfaces, encoding="utf-8")
    out = _cli("run", str(f), "--out", str(tmp_path / "run"), cwd=tmp_path)
    assert out.returncode == 2
    line = one_line(out.stderr)
    assert "bad.toml" in line and text in line, line
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    ("extra", "what"),
    [
        ("[[formation.stages]]\nn_robots = 3\nR_star = 12.0\n", "formation.stages"),
        ("[[events]]\nkind = \"set\"\ntime = 1.0\nvalues = { R_star = 12.0 }\n",
         "events of kind 'set'"),
    ],
)  # fmt: skip
def test_what_reshapes_the_one_formation_is_refused(tmp_path: Path, extra: str, what: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(BASE + extra + "[[surfaces]]\nrobots = 6\n", encoding="utf-8")
    with pytest.raises(ValueError, match=f"surfaces: not allowed with {what}"):
        sb.simulate(str(f))


def test_the_run_folder_keeps_each_robots_surface(tmp_path: Path) -> None:
    out = _cli("run", RINGS, "--out", "run", "--set", "sim.duration=40", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    run = tmp_path / "run"
    assert (run / "figures" / "field.png").is_file()  # each surface's own field
    assert (run / "figures" / "field-surface-1.png").is_file()
    doc = json.loads((run / "metrics.json").read_text(encoding="utf-8"))
    assert [s["R_star"] for s in doc["surfaces"]] == [12.0, 24.0]
    assert doc["spacing_cv"] == max(s["metrics"]["spacing_cv"] for s in doc["surfaces"])
    back = read_run(run)
    assert back.surfaces() is not None
    again = all_metrics(back)
    for k in ("band_fraction_final", "spacing_cv", "time_to_band"):
        assert again[k] == pytest.approx(doc[k], nan_ok=True), k
    # A forged description is refused, naming the file.
    t = pq.read_table(run / "trajectory.parquet")
    meta = dict(t.schema.metadata)
    meta[b"swarmband.surfaces"] = b'{"formations": [], "which": [0]}'
    pq.write_table(t.replace_schema_metadata(meta), run / "trajectory.parquet")
    with pytest.raises(
        RunFolderError, match=r"trajectory\.parquet: malformed metadata swarmband\.surfaces"
    ):
        read_run(run)


def test_the_snapshots_draw_every_surface(rings: dict[str, sb.RunResult]) -> None:
    fig = rings["numpy"].plot("snapshots")
    ax = fig.axes[0]
    target = next(ln for ln in ax.get_lines() if ln.get_label().startswith("$R^*$"))
    x, y = (np.asarray(a, dtype=float) for a in target.get_data())
    radii = np.unique(np.round(np.hypot(x, y)[np.isfinite(x)], 6))
    assert radii.tolist() == [12.0, 24.0]


def test_params_shows_each_surface_with_its_own_robots_and_bound(tmp_path: Path) -> None:
    out = _cli("params", RINGS, "--json", cwd=tmp_path)
    assert out.returncode == 0 and out.stderr == "", out.stderr
    doc = json.loads(out.stdout)
    got = [(s["R_star"], s["n_robots"], s["dR_avoid"], s["dispersion_ok"]) for s in doc["surfaces"]]
    assert got == [(12.0, 8, 7.5, True), (24.0, 16, 8.5, True)]
    assert doc["surfaces"][1]["dR_avoid_max"] == pytest.approx(2 * math.pi * 24 / 16)
    # A surface's dR_avoid above its own bound (29) is warned of, naming that surface.
    f = tmp_path / "wide.toml"
    text = (S_BUILTIN / f"{RINGS}.toml").read_text(encoding="utf-8")
    f.write_text(text.replace("dR_avoid = 8.5", "dR_avoid = 9.9"), encoding="utf-8")
    out = _cli("run", str(f), "--out", "run", "--set", "sim.duration=1", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    warned = [ln for ln in out.stderr.splitlines() if "warning" in ln]
    assert len(warned) == 1 and "surfaces.1.dR_avoid: dR_avoid = 9.9 m" in warned[0]
    assert "for 16 robots" in warned[0]


# -- the even mode on several surfaces -----------------------------------------------------

EVEN = "even-surfaces"


@pytest.fixture(scope="module")
def even_rings() -> dict[str, sb.RunResult]:
    """even-surfaces (two rings, dR_avoid nobody tuned) in both modes, and the even mode on
    the compiled backend, on one seed."""
    runs = {m: sb.simulate(EVEN, {"formation.spacing": m}, seed=1) for m in ("even", "paper")}
    runs["numba"] = sb.simulate(EVEN, {"sim.kernel": "numba"}, seed=1)
    return runs


def test_the_even_mode_spreads_each_surface_among_its_own_robots(
    even_rings: dict[str, sb.RunResult],
) -> None:
    r = even_rings["even"]
    tr, m = r.trajectory, r.metrics
    assert m["collisions"] == 0 and m["time_to_band_all"] <= 60.0
    per = surface_metrics(tr)
    assert [s["robots"] for s in per] == [list(range(10)), list(range(10, 30))]
    for s, R in zip(per, (15.0, 30.0), strict=True):
        assert s["R_star"] == R and s["metrics"]["spacing_cv"] <= 0.05
        assert s["metrics"]["band_fraction_final"] == 1.0
        radius = np.hypot(*tr.pos[-1, s["robots"]].T)
        assert np.all(abs(radius - R) <= 2.0)  # on its own ring, not the other
    # the paper's field with the same untuned dR_avoid (3 m) leaves the rings bunched
    assert even_rings["paper"].metrics["spacing_cv"] > 0.5


def test_the_compiled_path_runs_the_even_mode_on_surfaces(
    even_rings: dict[str, sb.RunResult],
) -> None:
    a, b = even_rings["even"], even_rings["numba"]
    assert np.allclose(a.trajectory.pos, b.trajectory.pos, atol=1e-6)
    assert b.metrics["spacing_cv"] == pytest.approx(a.metrics["spacing_cv"], abs=1e-6)


def _window_deltas(spec: object, own: np.ndarray, group_on: bool) -> np.ndarray:
    """Each robot's spacing correction Delta in one even-mode step from ``own`` positions."""
    from dataclasses import replace

    from swarmband.fields.even import spacing_correction
    from swarmband.sim import Engine
    from swarmband.sim.backends import Heard, reference_neighbours, reference_repulsion
    from swarmband.sim.spacing import even_commands

    eng = Engine(spec)  # type: ignore[arg-type]
    n = own.shape[0]
    active = np.ones(n, dtype=bool)
    tg = eng.targets(0.0, own, active, np.full(n, n), None)
    tg = tg if group_on else replace(tg, group=None)
    heard = Heard(positions=own, fresh=active.copy())
    nb = reference_neighbours(spec, own, active, heard, tg.spacing_range)
    got: list[np.ndarray] = []

    def recording(*args: object) -> tuple[np.ndarray, np.ndarray]:
        delta, lone = spacing_correction(*args)  # type: ignore[arg-type]
        got.append(delta)
        return delta, lone

    rep = reference_repulsion(own, tg.fp, nb, np.zeros((0, 2)), 25.0)
    even_commands(spec.plan.even, own, tg, 0.0, 1.0, active, nb, rep, recording)  # type: ignore[attr-defined]
    return got[0]


def test_a_robots_spacing_window_takes_the_robots_of_its_own_surface_only() -> None:
    """Moving the outer ring's robots changes nothing in the inner ring's spacing terms
    (they still repel and are guarded against); without the surfaces' groups it would."""
    from swarmband.workflow import prepare

    spec = prepare(EVEN).spec
    rng = np.random.default_rng(4)
    ang = np.r_[np.linspace(0.0, 2 * np.pi, 10, endpoint=False) + rng.normal(0, 0.2, 10),
                rng.uniform(0, 2 * np.pi, 20)]  # fmt: skip
    R = np.r_[np.full(10, 15.0), np.full(20, 22.0)]  # the outer robots within sensing range
    own = np.c_[R * np.cos(ang), R * np.sin(ang)]
    moved = own.copy()
    moved[10:] = np.c_[22.0 * np.cos(ang[10:] + 0.3), 22.0 * np.sin(ang[10:] + 0.3)]
    a, b = _window_deltas(spec, own, True), _window_deltas(spec, moved, True)
    np.testing.assert_array_equal(a[:10], b[:10])
    assert np.any(a[:10] != 0.0)  # the inner ring is not yet even: it has a correction
    a0, b0 = _window_deltas(spec, own, False), _window_deltas(spec, moved, False)
    assert not np.array_equal(a0[:10], b0[:10])


def test_the_even_mode_rechooses_each_surfaces_dR_avoid_for_its_own_members() -> None:
    """dR_avoid at most half the even gap of each surface, for the members it has."""
    from swarmband.sim import Engine
    from swarmband.workflow import prepare

    spec = prepare(EVEN, {"formation.dR_avoid": 9.0}).spec
    eng = Engine(spec)
    n = spec.swarm.n
    own = spec.swarm.init_pos
    active = np.ones(n, dtype=bool)
    tg = eng.targets(0.0, own, active, np.full(n, n), None)
    gap_in, gap_out = 2 * np.pi * 15.0 / 10, 2 * np.pi * 30.0 / 20
    d = np.asarray(tg.fp.dR_avoid)
    assert np.allclose(d[:10], 0.5 * gap_in) and np.allclose(d[10:], 0.5 * gap_out)
    active[10:20] = False  # half the outer ring gone: its gap doubles, its cap too
    tg = eng.targets(0.0, own, active, np.full(n, 20), None)
    d = np.asarray(tg.fp.dR_avoid)
    assert np.allclose(d[:10], 0.5 * gap_in) and np.allclose(d[20:], 9.0)  # 0.5 x 18.8 > 9


def test_each_robot_counts_the_members_of_its_surface_it_hears() -> None:
    """Lossy links: each robot re-chooses its surface's dR_avoid for the members of that
    surface it has heard from (``[n, n]``, row i robot i's), as the process runtime's robot
    does from its own picture (``[n]``); a failed member counts until the timeout."""
    from swarmband.sim import Engine
    from swarmband.workflow import prepare

    spec = prepare(EVEN, {"formation.dR_avoid": 9.0}).spec
    eng = Engine(spec)
    n = spec.swarm.n
    own = spec.swarm.init_pos
    active = np.ones(n, dtype=bool)
    heard = np.ones((n, n), dtype=bool)
    heard[12, 10:25] = False  # robot 12 has heard 5 of the other 19 on the outer ring
    heard[3, :10] = False  # robot 3 none of the inner ring's other 9
    heard[20, :10] = False  # the inner ring is not robot 20's: its count does not change
    tg = eng.targets(0.0, own, active, np.full(n, n), None, members=heard)
    d = np.asarray(tg.fp.dR_avoid)
    cap = lambda R, k: 0.5 * 2 * np.pi * R / k  # noqa: E731  (half the even gap)
    assert d[12] == pytest.approx(min(9.0, cap(30.0, 6)))  # 5 heard + itself: the 9 m
    assert d[3] == pytest.approx(min(9.0, cap(15.0, 1)))
    assert d[20] == pytest.approx(cap(30.0, 20)) and d[11] == pytest.approx(cap(30.0, 20))
    assert d[0] == pytest.approx(cap(15.0, 10))
    assert np.asarray(tg.group).tolist() == [0] * 10 + [1] * 20  # the spacing groups stay
    # The runtime's one robot, from its own row, steers to the same surface.
    for i in (3, 12, 20, 0):
        mine = np.zeros(n, dtype=bool)
        mine[i] = True
        one = eng.targets(0.0, own, mine, np.full(n, n), None, members=heard[i])
        assert np.asarray(one.fp.dR_avoid)[i] == d[i]
        assert np.asarray(one.center)[i].tolist() == np.asarray(tg.center)[i].tolist()
        assert np.asarray(one.fp.R_star)[i] == np.asarray(tg.fp.R_star)[i]


def test_a_failed_member_counts_on_its_surface_until_the_timeout() -> None:
    """Perfect links: the surface's count keeps a silent member until comms.timeout, as the
    swarm's count does (one formation) and as the process runtime's robots hear it."""
    from swarmband.sim import Engine
    from swarmband.workflow import prepare

    spec = prepare(EVEN, {"formation.dR_avoid": 9.0, "comms.timeout": 2.0}).spec
    eng = Engine(spec)
    n = spec.swarm.n
    own = spec.swarm.init_pos
    active = np.ones(n, dtype=bool)
    eng.net.exchange(0.0, own, active)
    active[10:20] = False  # ten of the outer ring fail just after t = 0
    for t, count in ((1.0, 20), (3.0, 10)):
        eng.net.exchange(t, own, active)
        heard = eng.hear(t, own, active)
        tg = eng.targets(t, own, active, eng.net.members_known(t, active), None,
                         members=heard.fresh)  # fmt: skip
        assert np.asarray(tg.fp.dR_avoid)[25] == pytest.approx(
            min(9.0, 0.5 * 2 * np.pi * 30.0 / count)
        ), t


def test_the_log_follows_each_surfaces_dR_avoid_not_the_template(tmp_path: Path) -> None:
    """The one [formation] is only the surfaces' template: the log says when a surface's
    dR_avoid changes (here: ten of the outer ring fail, and after the timeout its gap
    doubles), and never 'formation now ...'; the run folder and the parameters figure keep
    each surface's dR_avoid per step."""
    text = (S_BUILTIN / "even-surfaces.toml").read_text(encoding="utf-8")
    text = text.replace("dR_avoid = 3.0 ", "dR_avoid = 12.0 ").replace(
        "[sim]", '[[events]]\ntime = 10.0\nkind = "fail"\nrobots = [10, 11, 12, 13, 14, 15, 16, '
        "17, 18, 19]\n\n[comms]\ntimeout = 2.0\n\n[sim]"
    )
    path = tmp_path / "fail.toml"
    path.write_text(text, encoding="utf-8")
    run = sb.simulate(str(path), {"sim.duration": 20.0})
    log = run.trajectory.meta["log"]
    changes = [line for line in log if "surface" in line]
    assert changes == [f"t = 12.00 s: surface 1 now dR_avoid = {0.5 * 2 * np.pi * 30 / 10:.3g}"]
    assert not any("formation now" in line for line in log)
    # ... and the run folder keeps each surface's dR_avoid per step, which the figure draws
    run.write(tmp_path / "run", figures=False)
    back = read_run(tmp_path / "run")
    t = back.t
    inner, outer = back.formation["dR_avoid_s0"], back.formation["dR_avoid_s1"]
    np.testing.assert_allclose(inner, 0.5 * 2 * np.pi * 15 / 10)
    np.testing.assert_allclose(outer[t < 12.0 - 1e-9], 0.5 * 2 * np.pi * 30 / 20)
    np.testing.assert_allclose(outer[t >= 12.0 - 1e-9], 0.5 * 2 * np.pi * 30 / 10)
    from swarmband.plot.parameters import parameters_figure

    fig = parameters_figure(back)
    drawn = {ln.get_label(): ln.get_ydata() for ln in fig.axes[2].get_lines()}
    np.testing.assert_allclose(drawn["surface 1: ΔR_avoid"], outer)
    np.testing.assert_allclose(fig.axes[0].get_lines()[2].get_ydata(), 30.0)  # surface 1's A


def test_the_process_recorder_keeps_each_surfaces_dR_avoid() -> None:
    """The process runtime's recorder (no Zenoh: a stand-in session) records each surface's
    dR_avoid for the members it hears on it, and logs a change as the simulator does."""
    from swarmband.runtime.auth import SwarmKey
    from swarmband.runtime.recorder import SwarmRecorder
    from swarmband.workflow import prepare

    class Session:
        def declare_subscriber(self, *a: object, **k: object) -> None:
            return None

        def liveliness(self) -> Session:
            return self

    spec = prepare(EVEN, {"formation.dR_avoid": 12.0, "comms.timeout": 2.0}).spec
    rec = SwarmRecorder(Session(), spec, "swarm", SwarmKey(b"k" * 32), epoch=0.0)
    rec.tokens = set(range(30))
    rec.heard_at[:] = 0.0
    rec._sample(0.0)
    rec.tokens -= set(range(10, 20))  # ten of the outer ring gone
    rec._sample(1.0)
    got = rec.rec.surface_avoid[:2]
    np.testing.assert_allclose(got[:, 0], 0.5 * 2 * np.pi * 15 / 10)
    np.testing.assert_allclose(got[:, 1], [0.5 * 2 * np.pi * 30 / 20, 0.5 * 2 * np.pi * 30 / 10])
    assert f"t = 1.00 s: surface 1 now dR_avoid = {0.5 * 2 * np.pi * 30 / 10:.3g}" in rec.log
